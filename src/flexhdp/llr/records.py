"""The records the LLR's kernels take, each built by one keyword-only factory.

[P] is Helmer, de Visser & van Kampen, "Flexible HDP for RL in Quadrotors", AIAA 2018-2134.

A kernel of :mod:`flexhdp.llr.kernels` takes its arguments as a few records: the memory's arrays
(:func:`sample_arrays`), the map from base inputs to features and keys (:func:`feature_map`), the
settings of a query (:func:`fit_settings`) and of an insertion (:func:`insert_settings`), and the
neighbour index (:func:`index_record`, packing a k-d tree of :func:`kd_tree`;
:mod:`flexhdp.llr._index`). Each is
a plain tuple rather than a namedtuple, because numba types a plain tuple argument in C and a
namedtuple by a Python-level lookup, about 2 us more on every call of a kernel that takes
~20 us. So that no field can land in the wrong slot:

- the slot of every field is a named constant below (``FIT_K``, ``FIT_RIDGE``, ...), the one
  place that says it: a factory writes each field to its constant's slot, and a kernel reads it
  as ``settings[FIT_K]`` (numba freezes the constant, so that is the tuple's static item);
- every factory takes its fields by keyword only, and converts each to the one type the compiled
  kernels were specialised for (except :func:`kd_tree`, which runs inside compiled code, where
  numba takes no keyword-only parameters: its callers name the fields);
- each switch has codes of its own (weightings 10, 11; extrapolations 20, 21), which
  :func:`fit_settings` checks, so a weighting given as the extrapolation is an error, not a
  silent change of the fit.

The factories run when a record's fields change (construction, a structural change, a new
setting), never per query or insertion.
"""

from __future__ import annotations

from typing import Any, Final, cast

import numba
import numpy as np

import flexhdp._kernel_cache  # noqa: F401  (first: the stamps of this module's cached kernels)
from flexhdp._validation import fail

__all__ = [
    "LINEAR",
    "NEAREST",
    "TRICUBE",
    "UNIFORM",
    "FeatureMap",
    "FitSettings",
    "InsertSettings",
    "KDTree",
    "MemoryView",
    "NeighbourIndex",
    "SampleArrays",
    "feature_map",
    "fit_settings",
    "index_record",
    "insert_settings",
    "kd_tree",
    "memory_view",
    "sample_arrays",
    "view_at",
    "view_at_count",
]

# The fit's switches, codes distinct across switches.
#: Weighting: every neighbour weighs 1 (eq. 10).
UNIFORM = 10
#: Weighting: tricube weights of the key distance.
TRICUBE = 11
#: Extrapolation: the affine model everywhere (eq. 9).
LINEAR = 20
#: Extrapolation: the nearest neighbour's output outside the neighbours' box.
NEAREST = 21

# Slots of SampleArrays.
ARR_KEYS_T: Final = 0
ARR_X: Final = 1
ARR_Y: Final = 2
ARR_AGES: Final = 3
ARR_D2: Final = 4
# Slots of FeatureMap.
MAP_SCALES: Final = 0
MAP_DERIVED: Final = 1
# Slots of FitSettings.
FIT_K: Final = 0
FIT_FEWER: Final = 1
FIT_RIDGE: Final = 2
FIT_BOUNDS: Final = 3
FIT_WEIGHTING: Final = 4
FIT_EXTRAPOLATION: Final = 5
FIT_MAX_CONDITION: Final = 6
# Slots of InsertSettings.
INS_K: Final = 0
INS_EPS_EFF: Final = 1
INS_BOUNDS: Final = 2

#: ``(tkeys, perm, start, stop, lo, hi)``: the tree's keys in leaf order, shape (n_features,
#: n_tree); their sample indices, shape (n_tree,); each node's range ``start[i] : stop[i]`` of
#: those; and each node's bounding box ``lo[i], hi[i]``, shape (n_nodes, n_features).
KDTree = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: ``(ints, floats)``: a tree packed by :func:`neighbour_index`, or two empty arrays (no tree).
NeighbourIndex = tuple[np.ndarray, np.ndarray]

# Slots of KDTree and NeighbourIndex.
TREE_KEYS: Final = 0
TREE_PERM: Final = 1
TREE_START: Final = 2
TREE_STOP: Final = 3
TREE_LO: Final = 4
TREE_HI: Final = 5
INDEX_INTS: Final = 0
INDEX_FLOATS: Final = 1

# Slots of MemoryView.
VIEW_SAMPLES: Final = 0
VIEW_INDEX: Final = 1
VIEW_COUNT: Final = 2
VIEW_MAP: Final = 3
VIEW_FIT: Final = 4
VIEW_INSERT: Final = 5
VIEW_BOUNDS: Final = 6
VIEW_TRACES: Final = 7
VIEW_IS_LIVE: Final = 8
VIEW_LIVE: Final = 9
VIEW_N_LIVE: Final = 10

SampleArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
FeatureMap = tuple[np.ndarray, np.ndarray]
FitSettings = tuple[int, bool, float, np.ndarray, int, int, float]
InsertSettings = tuple[int, float, np.ndarray]
#: Everything a compiled caller's kernel takes of one memory (:func:`memory_view`).
MemoryView = tuple[
    SampleArrays,
    NeighbourIndex,
    int,
    FeatureMap,
    FitSettings,
    InsertSettings,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    int,
]


def _pack(fields: dict[int, Any]) -> tuple[Any, ...]:
    # a tuple with each field at its slot; a missing or doubled slot is a KeyError here
    return tuple(fields[slot] for slot in range(len(fields)))


def sample_arrays(
    *, keys_t: np.ndarray, x: np.ndarray, y: np.ndarray, ages: np.ndarray, d2: np.ndarray
) -> SampleArrays:
    """The memory's record.

    Parameters
    ----------
    keys_t : ndarray, shape (n_features, slots)
        Stored keys, a column per sample.
    x : ndarray, shape (slots, n_features)
        Stored physical inputs (base inputs, then derived features).
    y : ndarray, shape (slots, n_outputs)
        Stored outputs.
    ages : ndarray, shape (slots,)
        Ages of the samples.
    d2 : ndarray, shape (KNN_BLOCK,)
        Scratch space of the neighbour search.
    """
    fields = {ARR_KEYS_T: keys_t, ARR_X: x, ARR_Y: y, ARR_AGES: ages, ARR_D2: d2}
    return cast(SampleArrays, _pack(fields))


def feature_map(*, scales: np.ndarray, derived: np.ndarray) -> FeatureMap:
    """The feature map's record.

    Parameters
    ----------
    scales : ndarray, shape (n_features,)
        Key divisors, ``key = feature / scale``.
    derived : ndarray, shape (3, n_derived), int64
        Derived feature ``d`` is ``x[i] * x[j]`` when ``j >= 0``, else ``x[i] ** power``, with
        ``(i, j, power) = derived[:, d]`` ([P] Sec. IV, item 5).
    """
    return cast(FeatureMap, _pack({MAP_SCALES: scales, MAP_DERIVED: derived}))


def fit_settings(
    *,
    k: int,
    fit_fewer: bool,
    ridge: float,
    bounds: np.ndarray,
    weighting: int,
    extrapolation: int,
    max_condition: float,
) -> FitSettings:
    """The query's settings record.

    Parameters
    ----------
    k : int
        Number of neighbours.
    fit_fewer : bool
        With fewer than ``k`` samples: fit on those (True) or return zeros (False).
    ridge : float
        Ridge weight (0: pseudo-inverse).
    bounds : ndarray, shape (2, n_outputs)
        Output bounds, low then high (+-inf for none).
    weighting : int
        ``UNIFORM`` or ``TRICUBE``.
    extrapolation : int
        ``LINEAR`` or ``NEAREST``.
    max_condition : float
        Largest condition number of the centred key design whose directions all get a slope
        (inf: the fit of eq. 10).
    """
    if weighting not in (UNIFORM, TRICUBE):
        fail("weighting", "fit_settings", f"UNIFORM ({UNIFORM}) or TRICUBE ({TRICUBE})", weighting)
    if extrapolation not in (LINEAR, NEAREST):
        fail(
            "extrapolation",
            "fit_settings",
            f"LINEAR ({LINEAR}) or NEAREST ({NEAREST})",
            extrapolation,
        )
    fields = {
        FIT_K: int(k),
        FIT_FEWER: bool(fit_fewer),
        FIT_RIDGE: float(ridge),
        FIT_BOUNDS: bounds,
        FIT_WEIGHTING: int(weighting),
        FIT_EXTRAPOLATION: int(extrapolation),
        FIT_MAX_CONDITION: float(max_condition),
    }
    return cast(FitSettings, _pack(fields))


def insert_settings(*, k: int, eps_eff: float, bounds: np.ndarray) -> InsertSettings:
    """The insertion's settings record.

    Parameters
    ----------
    k : int
        Number of neighbours of the tolerance rule.
    eps_eff : float
        Threshold of the tolerance rule on the mean neighbour distance.
    bounds : ndarray, shape (2, n_outputs)
        Output bounds, low then high; a new sample's outputs are clipped to them.
    """
    fields = {INS_K: int(k), INS_EPS_EFF: float(eps_eff), INS_BOUNDS: bounds}
    return cast(InsertSettings, _pack(fields))


def memory_view(
    *,
    samples: SampleArrays,
    index: NeighbourIndex,
    count: int,
    fmap: FeatureMap,
    fit: FitSettings,
    insert: InsertSettings,
    bounds: np.ndarray,
    traces: np.ndarray,
    is_live: np.ndarray,
    live: np.ndarray,
    n_live: int,
) -> MemoryView:
    """One memory as a compiled caller's kernel takes it, in the slots ``VIEW_*``: its records,
    its sample count, its output bounds and its eligibility traces with their live list.

    Unlike the other records, this one is built for every call of such a kernel (the count
    changes with every insertion), so the tuple is written out in slot order rather than packed
    from a dict; a test checks every slot against its constant.

    Parameters
    ----------
    samples, index, fmap, fit, insert
        The records of :func:`sample_arrays`, :func:`index_record`, :func:`feature_map`,
        :func:`fit_settings` and :func:`insert_settings`.
    count : int
        Number of stored samples N; the caller guarantees a free slot at ``count``.
    bounds : ndarray, shape (2, n_outputs)
        Output bounds, low then high, of the output updates.
    traces, is_live, live : ndarray, shape (slots,)
        Eligibility traces, whether each is on the live list, and the list.
    n_live : int
        Length of the live list.
    """
    return (samples, index, count, fmap, fit, insert, bounds, traces, is_live, live, n_live)


@numba.njit(cache=True)
def view_at_count(view: MemoryView, count: int) -> MemoryView:
    """``view`` with ``count`` samples: the memory as it stands after a kernel has written
    samples at its free slots, for a later query in the same call (the index's buffer reaches to
    the count, so the answer is the one of the memory with those samples settled)."""
    return view_at(view, count, view[VIEW_N_LIVE])


@numba.njit(cache=True)
def view_at(view: MemoryView, count: int, n_live: int) -> MemoryView:
    """``view`` with ``count`` samples and ``n_live`` live traces: :func:`view_at_count` after a
    kernel has also set traces (the critic's step)."""
    return (
        view[VIEW_SAMPLES],
        view[VIEW_INDEX],
        count,
        view[VIEW_MAP],
        view[VIEW_FIT],
        view[VIEW_INSERT],
        view[VIEW_BOUNDS],
        view[VIEW_TRACES],
        view[VIEW_IS_LIVE],
        view[VIEW_LIVE],
        n_live,
    )


@numba.njit(cache=True)
def kd_tree(
    tkeys: np.ndarray,
    perm: np.ndarray,
    start: np.ndarray,
    stop: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> KDTree:
    """The tree's record (fields as :data:`KDTree`), in the slots ``TREE_*``.

    It is built inside compiled code, where numba takes no keyword-only parameters, so every
    call names its fields by keyword instead.
    """
    return (tkeys, perm, start, stop, lo, hi)


def index_record(*, ints: np.ndarray, floats: np.ndarray) -> NeighbourIndex:
    """The index record (fields as :func:`neighbour_index` packs them), in the slots ``INDEX_*``."""
    fields = {INDEX_INTS: ints, INDEX_FLOATS: floats}
    return cast(NeighbourIndex, tuple(fields[slot] for slot in range(len(fields))))
