"""What a trial file says it is: the study trial it was made for.

A study reuses a finished trial's file on resume, so the file must prove that it belongs to
this study's trial and not to another one that happens to have the same name (a file copied
from another study, a study run with another seed or episode count, a trial file renamed).
:class:`TrialIdentity` is that proof: the agent, the trial index, the trial's seed, the
episodes it was run for, the fingerprint of its agent's configuration and the version of the
file format. The study runner reuses a file only when every field matches
(:meth:`TrialIdentity.differences`), and the assembly of the study-wide files checks the same.

Files written before the identity existed (format 1) record the agent, the trial and the seed
but neither the episodes nor the fingerprint; their episodes are taken from their arrays and
their fingerprint is unknown (None), which :meth:`TrialIdentity.differences` reports apart
(:attr:`TrialIdentity.legacy`) so that a caller decides what an old file is worth.
"""

from __future__ import annotations

from dataclasses import dataclass

from flexhdp import formats

__all__ = ["TRIAL_FORMAT_VERSION", "TrialIdentity"]

#: Version of the trial files written now (:data:`flexhdp.formats.TRIAL_FILE`).
TRIAL_FORMAT_VERSION = formats.TRIAL_FILE


@dataclass(frozen=True)
class TrialIdentity:
    """The study trial a trial file was made for.

    Attributes
    ----------
    agent : str
    trial : int
        0-based index.
    seed_entropy : int
    spawn_key : tuple of int
        The trial's ``SeedSequence``.
    episodes : int or None
        Episodes the trial was run for (None: a failed trial of a format-1 file).
    fingerprint : str or None
        SHA-256 of the agent's configuration
        (:func:`flexhdp.experiment.directory.agent_fingerprint`); None in a format-1 file.
    format_version : int
        Version of the file format (:data:`TRIAL_FORMAT_VERSION` for a file written now).
    """

    agent: str
    trial: int
    seed_entropy: int
    spawn_key: tuple[int, ...]
    episodes: int | None
    fingerprint: str | None
    format_version: int = TRIAL_FORMAT_VERSION

    @property
    def legacy(self) -> bool:
        """True for a file older than the identity: its fingerprint cannot be checked."""
        return self.format_version < TRIAL_FORMAT_VERSION or self.fingerprint is None

    def differences(self, expected: TrialIdentity) -> list[str]:
        """How this (a file's) identity differs from ``expected`` (the study's), as phrases.

        A field this identity does not record (None, in an older file) is not compared;
        :attr:`legacy` says whether that happened. A newer format than this package writes is a
        difference: its fields may mean something else.
        """
        found = []
        pairs = (
            ("agent", self.agent, expected.agent),
            ("trial", self.trial, expected.trial),
            ("seed entropy", self.seed_entropy, expected.seed_entropy),
            ("seed spawn key", tuple(self.spawn_key), tuple(expected.spawn_key)),
            ("episodes", self.episodes, expected.episodes),
            ("config fingerprint", self.fingerprint, expected.fingerprint),
        )
        for what, mine, theirs in pairs:
            if mine is not None and mine != theirs:
                found.append(f"{what} {_short(mine)} in the file, {_short(theirs)} in the study")
        if self.format_version > TRIAL_FORMAT_VERSION:
            found.append(
                f"format version {self.format_version}, newer than this flexhdp reads "
                f"({TRIAL_FORMAT_VERSION})"
            )
        return found


def _short(value: object) -> str:
    """A fingerprint by its first 12 characters; anything else by its repr."""
    if isinstance(value, str) and len(value) == 64:
        return value[:12] + "..."
    return repr(value)
