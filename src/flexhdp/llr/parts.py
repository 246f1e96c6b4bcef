"""The LLR as the methods written outside its class body see it: its parts and its records.

:class:`~flexhdp.llr.LLR` keeps its state in four parts, its
:class:`~flexhdp.llr.variables.Variables`, :class:`~flexhdp.llr.settings.Settings`,
:class:`~flexhdp.llr.memory.SampleMemory` and :class:`~flexhdp.llr.search_index.SearchIndex`,
and in the kernel records it builds from them (:mod:`flexhdp.llr.records`). Its methods of one
concept are written in that concept's module (:mod:`flexhdp.llr.insertion`,
:mod:`flexhdp.llr.samples`, :mod:`flexhdp.llr.structure`) and named in its class body.
:class:`LLRParts` is what those methods may read, as a Protocol, so that they do not import the
LLR; :class:`Change` is what a structural change hands the LLR.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from flexhdp.llr.memory import SampleMemory
from flexhdp.llr.records import FeatureMap, FitSettings, InsertSettings
from flexhdp.llr.search_index import SearchIndex
from flexhdp.llr.settings import Settings
from flexhdp.llr.variables import Variables

__all__ = ["Change", "LLRParts"]


class Change(NamedTuple):
    """A structural change: the new variables and the samples mapped to them."""

    variables: Variables
    x: np.ndarray
    y: np.ndarray
    ages: np.ndarray
    traces: np.ndarray
    scales: np.ndarray


class LLRParts(Protocol):
    """The parts and records of an :class:`~flexhdp.llr.LLR` (set by its constructor)."""

    _variables: Variables
    _settings: Settings
    _mem: SampleMemory
    _index: SearchIndex
    #: The outputs' bounds, (2, n_outputs), as the kernels take them.
    _bounds: np.ndarray
    _feature_map: FeatureMap
    _fit_settings: FitSettings
    _insert_settings: InsertSettings
    #: A 1-element array for a scalar step of the trace update.
    _step: np.ndarray

    def __len__(self) -> int: ...

    @property
    def n_inputs(self) -> int: ...

    @property
    def k(self) -> int: ...

    def _restructure(self, change: Change) -> None: ...
