"""How Table 1's eigenworm errors depend on the constructed reference.

``modworm variations compare`` writes every trial's coefficients to ``DIR/trials.csv``.
This script recomputes each variation's forward/backward error (Eq. 34, mean ± 95 % CI
over the trials) against the coefficients of ideal travelling sine waves of several
wavelengths (``modworm.analysis.travelling_wave_coefficients``) and prints a Markdown
table, so that one can see which conclusions depend on the choice of reference.

    python scripts/table1_sensitivity.py DIR/trials.csv BASIS.npy [0.5 0.65 0.8 1.0]
"""

from __future__ import annotations

import csv
import sys

import numpy as np

from modworm.analysis import eigenworm_error, load_eigenworm_basis, travelling_wave_coefficients
from modworm.surveys.compare import mean_ci


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__)
        return 2
    trials_csv, basis_file = argv[0], argv[1]
    lams = [float(x) for x in argv[2:]] or [0.5, 0.65, 0.8, 1.0]
    basis = load_eigenworm_basis(basis_file)
    rows = list(csv.DictReader(open(trials_csv)))
    names = list(dict.fromkeys(r["variation"] for r in rows))
    head = "| variation | " + " | ".join(f"λ = {lam:g}: FWD / BWD" for lam in lams) + " |"
    print(head)
    print("|---" * (len(lams) + 1) + "|")
    for name in names:
        cells = []
        for lam in lams:
            ref = travelling_wave_coefficients(basis, wavelength_bl=lam)
            out = []
            for touch in ("posterior", "anterior"):
                errs = [
                    eigenworm_error(np.array(r["coefficients"].split(), float), ref)
                    for r in rows
                    if r["variation"] == name and r["touch"] == touch and r["coefficients"]
                ]
                m, h = mean_ci(errs)
                out.append(f"{100 * m:.1f} ± {100 * h:.1f}")
            cells.append(" / ".join(out))
        print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
