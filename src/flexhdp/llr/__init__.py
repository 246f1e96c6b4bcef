"""Flexible Local Linear Regression function approximators ([P] Sec. III.A, III.D, III.E, IV).

``LLR`` is the memory-based approximator with kNN affine fits; ``LLRQuery`` is a query's result;
``Rule`` names the insertion rules of :meth:`LLR.add`.
"""

from flexhdp.llr.approximator import LLR
from flexhdp.llr.insertion import Rule
from flexhdp.llr.query import LLRQuery

__all__ = ["LLR", "LLRQuery", "Rule"]
