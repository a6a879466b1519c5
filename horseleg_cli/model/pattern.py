"""The fixed sparsity pattern of the constraint Jacobian.

For each constraint family the Jacobian of one element is a fixed list of "slots"
(row within the element, side i or j, coordinate x / y / phi). `core.constraints` computes the slot
values in exactly this order; slots on the ground's columns are dropped with the mask made here.
"""

from __future__ import annotations

import numpy as np

# slot tables: (row within element, side 0=i / 1=j, coordinate 0=x 1=y 2=phi)
_PIN_SLOTS = [(0, 0, 0), (0, 0, 2), (0, 1, 0), (0, 1, 2), (1, 0, 1), (1, 0, 2), (1, 1, 1), (1, 1, 2)]
_SLIDER_SLOTS = [(0, 0, 0), (0, 0, 1), (0, 0, 2), (0, 1, 0), (0, 1, 1), (0, 1, 2), (1, 0, 2), (1, 1, 2)]
_ANGLE_SLOTS = [(0, 0, 2), (0, 1, 2)]
_DIST_SLOTS = [(0, 0, 0), (0, 0, 1), (0, 0, 2), (0, 1, 0), (0, 1, 1), (0, 1, 2)]


def _family_slots(model):
    """(family, rows per element, slot table, row offset) in row order."""
    return [
        (model.pins, 2, _PIN_SLOTS, model.row_offsets["pins"]),
        (model.sliders, 2, _SLIDER_SLOTS, model.row_offsets["sliders"]),
        (model.angle_drivers, 1, _ANGLE_SLOTS, model.row_offsets["angle_drivers"]),
        (model.distance_drivers, 1, _DIST_SLOTS, model.row_offsets["distance_drivers"]),
    ]


def _full_pattern(model) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = [], []
    for fam, per, slots, off in _family_slots(model):
        if fam.count == 0:
            continue
        slots = np.array(slots)
        k = np.arange(fam.count)[:, None]
        body = np.where(slots[None, :, 1] == 0, fam.bi[:, None], fam.bj[:, None])
        rows.append((off + per * k + slots[None, :, 0]).ravel())
        cols.append((3 * body + slots[None, :, 2]).ravel())
    if not rows:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(rows), np.concatenate(cols)


def jacobian_pattern(model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row and column of every structural non-zero, and the mask of full slots kept (off-ground)."""
    rows, cols = _full_pattern(model)
    keep = cols < model.n_coords
    return rows[keep], cols[keep], keep
