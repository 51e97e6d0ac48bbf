"""Issue 18's speed table: every row timed as a whole command, before and after, one sitting.

Each row is one ``modworm`` command run in a fresh process, pinned with ``taskset`` (one
core, ``taskset -c 1``; the batched row two, ``taskset -c 0,1``). Wall time is
``time.perf_counter`` around the process; CPU time (user + system) and peak memory come
from ``os.wait4``. The two trees run interleaved, row by row and repeat by repeat
(before, after, before, after, …), so a change of the machine's load hits both.

Compile caches: every (tree, row) gets its own fresh, empty user cache folder
(``XDG_CACHE_HOME``: the command line's default compile cache lives under it, as a
user's does). The first run of a row in it is the "cold" run; the repeats after it find
the cache warm (a user's second run).

    python scripts/bench_speed_table.py \\
        --before-python /work/main/.venv/bin/python --before-src /tmp/wt-before/src \\
        --after-python /work/main/.venv/bin/python --after-src src --out /tmp/bench18

writes ``/tmp/bench18.json`` (every timing record) and ``/tmp/bench18.md`` (the table).
``--from-json FILE.json`` rebuilds the table from a stored JSON without timing anything.
Stdlib only: the trees' own Python runs the commands.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

#: How a tree's Python starts the command line (the console script, without needing it).
LAUNCH = "import sys; from modworm.cli import main; sys.argv[0] = 'modworm'; sys.exit(main())"

#: Reads the simulation's own wall time from a result file (not timed).
READ_WALL = "import sys, xarray; print(float(xarray.open_dataset(sys.argv[1]).attrs['wall_s']))"

#: The authors' eigenworm basis (48 angles x 7 modes) for the Table 1 row.
BASIS = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "eigenworms_48x7.npy"

RUN8 = ["run", "gentle-posterior", "--duration", "8", "--out", "{out}", "--quiet"]


def _variation(name: str) -> list[str]:
    return [*RUN8, "--set", f'model.variations=["{name}"]']


#: The rows. ``kind``: "wall" (the command's wall time is the value), or "metric" (a
#: number from the bench's JSON). ``cold``: the first run in the fresh cache is reported
#: as its own row (``<name>-cold``). ``target``: (how, argument): ``wall_max`` seconds,
#: ``ratio_max`` (row, factor: at most factor × that row's value in the same tree and
#: cache state), ``metric_min`` (the metric at least this).
ROWS: list[dict] = [
    {"name": "base8", "what": "8 s gentle posterior closed loop, base model",
     "argv": RUN8, "cold": True, "sim_wall": True, "target": None,
     "issue": "6.0 s wall"},
    {"name": "channels8", "what": '8 s, model.variations = ["channels"]',
     "argv": _variation("channels"), "cold": True, "sim_wall": True,
     "target": ("ratio_max", ("base8", 2.0)), "issue": "14.2 s"},
    {"name": "static8", "what": '8 s, model.variations = ["static-synapses"]',
     "argv": _variation("static-synapses"), "cold": True, "sim_wall": True,
     "target": ("ratio_max", ("base8", 2.0)), "issue": "69 s (11.5× base)"},
    {"name": "run1", "what": "repeated 1 s closed loop (`run gentle-posterior --duration 1`)",
     "argv": ["run", "gentle-posterior", "--duration", "1", "--out", "{out}", "--quiet"],
     "cold": True, "sim_wall": True, "target": ("wall_max", 2.5),
     "issue": "4.8–5.4 s wall (simulation 1.4 s)"},
    {"name": "scenario-list", "what": "`modworm scenario list`", "argv": ["scenario", "list"],
     "target": ("wall_max", 1.0), "issue": "2.1–3.2 s"},
    {"name": "neurons", "what": "`modworm neurons`", "argv": ["neurons"],
     "target": ("wall_max", 1.0), "issue": "2.1–3.2 s"},
    {"name": "ensemble", "what": "batched noise survey, 64 × 10 s, 2 cores (worm-s/s)",
     "argv": ["bench", "ensemble", "--sizes", "64", "--duration", "10", "--json", "{json}"],
     "after_extra": ["--workers", "2"], "cores": "0,1", "kind": "metric",
     "metric": "worm_s_per_s", "repeats": 1, "target": ("metric_min", 60.0),
     "issue": "21 worm-s/s"},
    {"name": "loop", "what": "closed loop, one worm, one core, marginal (× real time)",
     "argv": ["bench", "loop", "--no-scipy", "--json", "{json}"], "kind": "metric",
     "metric": "x_real_time", "target": ("metric_min", 30.0), "issue": "20.3× real time"},
    {"name": "validate-quick", "what": "`validate --quick` in an empty folder, empty cache",
     "argv": ["validate", "--quick", "--out", "{dir}/v", "--quiet"], "repeats": 1,
     "optional": True, "target": ("wall_max", 120.0), "issue": "3 min 13 s quiet"},
    {"name": "table1", "what": "Table 1 reproduction, N = 10 (the six rows: `variations "
     "compare --trials 10 --duration 8`)",
     "argv": ["variations", "compare", "--trials", "10", "--duration", "8", "--basis",
              str(BASIS), "--out", "{dir}/t1"], "repeats": 1,
     "optional": True, "target": ("wall_max", 360.0), "issue": "18 min"},
]  # fmt: skip

TREES = ("before", "after")


# --------------------------------------------------------------------------- table logic
def row_spec(name: str) -> dict:
    """The row ``name`` (a ``-cold`` suffix names the cold run of a row)."""
    base = name.removesuffix("-cold")
    for r in ROWS:
        if r["name"] == base:
            return r
    raise KeyError(name)


def record_value(rec: dict) -> float | None:
    """The value a record contributes: its metric, or its wall time; None if it failed."""
    if rec.get("rc", 0) != 0:
        return None
    spec = row_spec(rec["row"])
    if spec.get("kind") == "metric":
        return rec.get("metrics", {}).get(spec["metric"])
    return rec["wall_s"]


def summary(records: list[dict], row: str, tree: str) -> dict | None:
    """Median, best and count of one row's values in one tree (None when none ran)."""
    recs = [r for r in records if r["row"] == row and r["tree"] == tree]
    vals = [v for v in (record_value(r) for r in recs) if v is not None]
    if not vals:
        return None
    rate = row_spec(row).get("kind") == "metric"
    sims = [r["sim_wall_s"] for r in recs if r.get("sim_wall_s") is not None]
    return {
        "median": statistics.median(vals),
        "best": max(vals) if rate else min(vals),
        "n": len(vals),
        "failed": len(recs) - len(vals),
        "sim_median": statistics.median(sims) if sims else None,
    }


def judge(records: list[dict], row: str, tree: str) -> tuple[str, bool | None]:
    """(what the target asks, whether ``tree`` meets it) for ``row``; (``—``, None) if no
    target, None for met when it cannot be told."""
    spec = row_spec(row)
    s = summary(records, row, tree)
    target = spec.get("target")
    if target is None:
        return "—", None
    how, arg = target
    if row.endswith("-cold") and how != "ratio_max":
        return "—", None  # a time target is for the repeated (warm) run
    if s is None:
        return _target_text(how, arg), None
    if how == "wall_max":
        return _target_text(how, arg), s["median"] <= arg
    if how == "metric_min":
        return _target_text(how, arg), s["median"] >= arg
    if how == "ratio_max":
        ref_row, factor = arg
        ref_row = ref_row + ("-cold" if row.endswith("-cold") else "")
        ref = summary(records, ref_row, tree)
        if ref is None:
            return _target_text(how, arg), None
        return _target_text(how, arg), s["median"] / ref["median"] <= factor
    raise ValueError(how)


def _target_text(how: str, arg) -> str:
    if how == "wall_max":
        return f"≤ {_fmt_s(arg)}"
    if how == "metric_min":
        return f"≥ {arg:g}"
    return f"≤ {arg[1]:g}× {arg[0]}"


def _fmt_s(x: float) -> str:
    if x >= 120:
        whole = round(x)
        return f"{whole // 60} min {whole % 60:02d} s"
    return f"{x:.3g} s" if x < 10 else f"{x:.1f} s"


def _fmt_value(row: str, x: float) -> str:
    spec = row_spec(row)
    if spec.get("kind") == "metric":
        unit = "×" if spec["metric"] == "x_real_time" else " worm-s/s"
        return f"{x:.1f}{unit}"
    return _fmt_s(x)


def _cell(records: list[dict], row: str, tree: str) -> str:
    s = summary(records, row, tree)
    if s is None:
        failed = [r for r in records if r["row"] == row and r["tree"] == tree]
        return "failed" if failed else "not run"
    text = _fmt_value(row, s["median"])
    if s["n"] > 1:
        text += f" (best {_fmt_value(row, s['best'])}, n = {s['n']})"
    spec = row_spec(row)
    target = spec.get("target")
    if target and target[0] == "ratio_max":
        ref_row = target[1][0] + ("-cold" if row.endswith("-cold") else "")
        ref = summary(records, ref_row, tree)
        if ref is not None:
            text += f"; {s['median'] / ref['median']:.1f}× base"
    if s["sim_median"] is not None:
        text += f"; simulation {s['sim_median']:.2f} s"
    if s["failed"]:
        text += f"; {s['failed']} failed"
    return text


def table_rows(records: list[dict]) -> list[dict]:
    """One dict per row that has records, in the order of :data:`ROWS` (cold run first)."""
    out = []
    names = []
    for spec in ROWS:
        if spec.get("cold"):
            names.append(spec["name"] + "-cold")
        names.append(spec["name"])
    for name in names:
        if not any(r["row"] == name for r in records):
            continue
        spec = row_spec(name)
        b, a = summary(records, name, "before"), summary(records, name, "after")
        target, met = judge(records, name, "after")
        what = spec["what"] + (", cold cache (first run)" if name.endswith("-cold") else "")
        if spec.get("cold") and not name.endswith("-cold"):
            what += ", cache warm"
        out.append(
            {
                "row": name,
                "what": what,
                "issue": spec.get("issue", "") if not name.endswith("-cold") else "",
                "cores": spec.get("cores", "1"),
                "before": b,
                "after": a,
                "ratio": a["median"] / b["median"] if a and b else None,
                "target": target,
                "met": met,
                "before_cell": _cell(records, name, "before"),
                "after_cell": _cell(records, name, "after"),
            }
        )
    return out


def markdown(records: list[dict]) -> str:
    """The Markdown table: before, after, after/before, target, met."""
    lines = [
        "| what | issue (2026-12-18) | cores | before (b515689) | after | after/before "
        "| target | met? |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in table_rows(records):
        ratio = f"{r['ratio']:.2f}" if r["ratio"] is not None else "—"
        met = {True: "**yes**", False: "no", None: "—"}[r["met"]]
        lines.append(
            f"| {r['what']} | {r['issue']} | {r['cores']} | {r['before_cell']} "
            f"| {r['after_cell']} | {ratio} | {r['target']} | {met} |"
        )
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ timing
def _loadavg() -> list[float]:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def timed(argv: list[str], env: dict, cwd: Path, log: Path, timeout_s: float) -> dict:
    """Run ``argv`` once: wall time around it, CPU time and peak RSS from ``os.wait4``."""
    load0 = _loadavg()
    with open(log, "ab") as fh:
        fh.write(("\n$ " + " ".join(argv) + "\n").encode())
        fh.flush()
        t0 = time.perf_counter()
        p = subprocess.Popen(argv, env=env, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT,
                             start_new_session=True)  # fmt: skip
        timer = threading.Timer(timeout_s, lambda: os.killpg(p.pid, signal.SIGKILL))
        timer.start()
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        timer.cancel()
        p.returncode = os.waitstatus_to_exitcode(status)
    return {
        "wall_s": wall,
        "cpu_s": ru.ru_utime + ru.ru_stime,
        "user_s": ru.ru_utime,
        "sys_s": ru.ru_stime,
        "maxrss_mib": ru.ru_maxrss / 1024,
        "rc": p.returncode,
        "load_before": load0,
        "load_after": _loadavg(),
    }


class Bench:
    """Runs the rows for both trees, interleaved, and keeps every record."""

    def __init__(self, args):
        self.args = args
        self.work = Path(args.work or tempfile.mkdtemp(prefix="bench18-"))
        self.work.mkdir(parents=True, exist_ok=True)
        self.trees = {
            "before": (args.before_python, args.before_src),
            "after": (args.after_python, args.after_src),
        }
        self.records: list[dict] = []

    def env(self, tree: str, cache: Path) -> dict:
        env = dict(os.environ)
        src = self.trees[tree][1]
        if src:
            env["PYTHONPATH"] = str(Path(src).resolve())
        # the user's default cache (platformdirs' user cache dir under XDG_CACHE_HOME),
        # fresh per tree and row: what a user's first and later runs find
        env["XDG_CACHE_HOME"] = str(cache)
        for name in ("JAX_COMPILATION_CACHE_DIR", "MODWORM_NO_COMPILE_CACHE",
                     "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS",
                     "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"):  # fmt: skip
            env.pop(name, None)
        return env

    def one(self, spec: dict, tree: str, rep: int, cold: bool) -> dict:
        name = spec["name"]
        base = self.work / tree / name
        run_dir = base / f"rep{rep}"
        run_dir.mkdir(parents=True, exist_ok=True)
        cache = base / "jax-cache"
        fmt = {"out": str(run_dir / "out.nc"), "json": str(run_dir / "bench.json"),
               "dir": str(run_dir)}  # fmt: skip
        argv = [a.format(**fmt) for a in spec["argv"]]
        if tree == "after":
            argv += spec.get("after_extra", [])
        python = self.trees[tree][0]
        cmd = ["taskset", "-c", spec.get("cores", "1"), python, "-c", LAUNCH, *argv]
        env = self.env(tree, cache)
        rec = timed(cmd, env, run_dir, self.work / f"{tree}.log", self.args.timeout)
        now = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        rec.update(row=name + ("-cold" if cold else ""), tree=tree, rep=rep,
                   argv=["modworm", *argv], cores=spec.get("cores", "1"), at=now)  # fmt: skip
        if spec.get("kind") == "metric" and rec["rc"] == 0:
            rec["metrics"] = _bench_metrics(spec, Path(fmt["json"]))
        if spec.get("sim_wall") and rec["rc"] == 0:
            rec["sim_wall_s"] = _sim_wall(python, env, Path(fmt["out"]))
        for p in run_dir.glob("*.nc"):
            p.unlink()
        self.records.append(rec)
        self.save()
        v = record_value(rec)
        print(f"{rec['at']} {rec['row']:>20} {tree:>6} rep {rep}: wall {rec['wall_s']:.2f} s, "
              f"cpu {rec['cpu_s']:.2f} s, value {v}, rc {rec['rc']}, load {rec['load_before']}",
              flush=True)  # fmt: skip
        return rec

    def row(self, spec: dict) -> None:
        repeats = spec.get("repeats", self.args.repeats)
        rep = 0
        if spec.get("cold"):
            for tree in TREES:
                self.one(spec, tree, rep, cold=True)
            rep += 1
        first = []
        for i in range(repeats):
            walls = [self.one(spec, tree, rep, cold=False)["wall_s"] for tree in TREES]
            rep += 1
            first = first or walls
            # long rows: fewer repeats (a run over long_s: one; over long_s / 3: two)
            if i == 0 and max(first) > self.args.long_s:
                break
            if i == 1 and max(first) > self.args.long_s / 3:
                break

    def save(self) -> None:
        out = Path(self.args.out)
        meta = {
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "host": platform.node(),
            "platform": platform.platform(),
            "cpu_count": os.cpu_count(),
            "trees": {k: {"python": v[0], "src": v[1]} for k, v in self.trees.items()},
            "work": str(self.work),
        }
        data = {"meta": meta, "records": self.records}
        out.with_suffix(".json").write_text(json.dumps(data, indent=1))
        out.with_suffix(".md").write_text(markdown(self.records))


def _bench_metrics(spec: dict, path: Path) -> dict:
    """The bench's number: the best row with the metric (the 2-process row when there is
    one, for the ensemble), with the others kept by case."""
    rows = json.loads(path.read_text())["rows"]
    key = spec["metric"]
    out: dict = {"rows": rows}
    if spec["name"] == "ensemble":
        ens = [r for r in rows if r.get("n") == 64 and key in r]
        out[key] = max(r[key] for r in ens)
        out["one_process"] = next((r[key] for r in ens if "processes" not in r["case"]), None)
    else:
        out[key] = max(r[key] for r in rows if key in r)
    return out


def _sim_wall(python: str, env: dict, path: Path) -> float | None:
    try:
        p = subprocess.run([python, "-c", READ_WALL, str(path)], env=env, capture_output=True,
                           text=True, timeout=120, check=True)  # fmt: skip
        return float(p.stdout.strip())
    except (subprocess.SubprocessError, ValueError):
        return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before-python", default=sys.executable)
    ap.add_argument("--before-src", help="the before tree's src/ (PYTHONPATH)")
    ap.add_argument("--after-python", default=sys.executable)
    ap.add_argument("--after-src", help="the after tree's src/ (PYTHONPATH)")
    ap.add_argument("--out", required=True, help="writes OUT.json and OUT.md")
    ap.add_argument("--work", help="scratch folder (default: a new one in the temp dir)")
    ap.add_argument("--rows", help="comma-separated row names (default: all but optional)")
    ap.add_argument("--validate", action="store_true", help="also run validate --quick once")
    ap.add_argument("--table1", action="store_true", help="also run the Table 1 "
                    "reproduction once (≈ 20 min before, both trees)")  # fmt: skip
    ap.add_argument("--repeats", type=int, default=3, help="repeats of short rows (3)")
    ap.add_argument("--long-s", type=float, default=180.0, help="a run longer than this "
                    "is not repeated (over a third of it: repeated once)")  # fmt: skip
    ap.add_argument("--timeout", type=float, default=1800.0, help="per run, s")
    ap.add_argument("--from-json", help="only rebuild the table from this JSON")
    args = ap.parse_args(argv)
    if args.from_json:
        records = json.loads(Path(args.from_json).read_text())["records"]
        Path(args.out).with_suffix(".md").write_text(markdown(records))
        print(markdown(records))
        return 0
    if shutil.which("taskset") is None:
        sys.exit("taskset is needed (util-linux)")
    wanted = args.rows.split(",") if args.rows else None
    bench = Bench(args)
    t0 = time.perf_counter()
    for spec in ROWS:
        if wanted is not None and spec["name"] not in wanted:
            continue
        if wanted is None and spec.get("optional"):
            if not {"validate-quick": args.validate, "table1": args.table1}[spec["name"]]:
                continue
        bench.row(spec)
    bench.save()
    print(markdown(bench.records))
    where = Path(args.out).with_suffix(".json")
    print(f"total {time.perf_counter() - t0:.0f} s; records in {where}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
