"""The catalogue's soma positions: the packaged catalogue.csv's c302 columns, with
position_um the anterior–posterior one."""

from __future__ import annotations

import numpy as np

from modworm.data import catalogue


def test_soma_positions_are_the_c302_columns_and_position_um_is_their_y():
    cat = catalogue()
    assert cat.soma_um.shape == (cat.n, 3)
    assert not cat.soma_um.flags.writeable
    np.testing.assert_array_equal(cat.soma_um[:, 1], cat.position_um)
    # the AP coordinate spans the body (measured -289 … +410 µm), the other two its
    # cross-section (left–right 53 µm, dorsoventral 125 µm, measured)
    spans = np.ptp(cat.soma_um, axis=0)
    assert spans[1] > 500 and spans[0] < 200 and spans[2] < 200, spans
