"""The whole experiment of one agent: its environment, its learner and the run sizes.

The learner is either the MLAC agent of the paper (the ``[agent]`` and ``[curriculum]``
tables, :mod:`flexhdp.config.schema`) or a Stable-Baselines3 baseline (the ``[baseline]``
table, :mod:`flexhdp.config.baseline`), never both. An MLAC configuration leaves ``baseline``
unset, so its dict form (:func:`flexhdp.config.config_to_dict`), and with it the fingerprint of
a study directory, is what it was before baselines existed.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, InitVar, dataclass, field

from flexhdp._validation import fail, type_name
from flexhdp.config._ranges import Instance, Int, Items, Name, Text, check_fields, ranged
from flexhdp.config.baseline import BaselineConfig
from flexhdp.config.curriculum import CurriculumConfig
from flexhdp.config.evaluation import EvaluationConfig
from flexhdp.config.schema import MEMORY_NAMES, AgentConfig, EnvConfig

__all__ = ["ExperimentConfig"]

#: The tables of an MLAC configuration, which a baseline configuration must leave out.
_MLAC_TABLES = ("agent", "curriculum")


@dataclass(frozen=True)
class ExperimentConfig:
    """A whole experiment of one agent: environment, learner (MLAC or a baseline), run sizes.

    Parameters
    ----------
    name : str
        Name of the agent/experiment (used in result files).
    env : EnvConfig
    agent : AgentConfig or None
        The MLAC agent; required unless ``baseline`` is given, and absent when it is.
    curriculum : CurriculumConfig or None
        The MLAC agent's curriculum; required unless ``baseline`` is given, absent when it is.
    episodes : int
        Training episodes per trial (150 in the paper).
    trials : int
        Independent trials (64 in the paper).
    seed : int
        Root seed of the study.
    record_episodes : tuple of int
        1-based episodes whose trajectories every trial records (those > ``episodes`` are
        ignored).
    evaluation_interval : int
        n: after every n-th episode, and after the last, a trial measures the greedy return,
        one rollout of the unperturbed policy from s0 with learning off
        (:mod:`flexhdp.greedy`); 0 measures none. The training itself is the same either
        way.
    description : str
    baseline : BaselineConfig or None
        A Stable-Baselines3 algorithm trained instead of the MLAC agent (docs/baselines.md);
        None for an MLAC configuration.
    evaluation : EvaluationConfig or None
        The held-out evaluation (the ``[evaluation]`` table, docs/generalisation.md): after
        every ``evaluation.interval``-th episode and the last, the greedy policy is flown from
        M held-out starts; None: none (only the greedy return from s0 above).
    owner : str, keyword-only
        What error messages name as the owner of a bad value (the class name when built
        directly; a table and file, e.g. "[agent] of paper-ffa.toml", when loaded).
    """

    name: str = field(metadata=ranged(Name()))
    env: EnvConfig = field(metadata=ranged(Instance(EnvConfig)))
    # Optional only so that a baseline configuration can leave them out; __post_init__ requires
    # them when there is no baseline.
    agent: AgentConfig | None = field(
        default=None, metadata=ranged(Instance(AgentConfig, optional=True))
    )
    curriculum: CurriculumConfig | None = field(
        default=None, metadata=ranged(Instance(CurriculumConfig, optional=True))
    )
    episodes: int = field(default=150, metadata=ranged(Int(low=1)))
    trials: int = field(default=64, metadata=ranged(Int(low=1)))
    seed: int = field(default=0, metadata=ranged(Int(low=0)))
    # Episodes beyond `episodes` are allowed (and never recorded) so that a preset can be run
    # shorter with a single override.
    record_episodes: tuple[int, ...] = field(default=(), metadata=ranged(Items(Int(low=1))))
    evaluation_interval: int = field(default=1, metadata=ranged(Int(low=0)))
    description: str = field(default="", metadata=ranged(Text()))
    # Last, so that an MLAC configuration's fields keep their positions and its dict its order.
    baseline: BaselineConfig | None = field(
        default=None, metadata=ranged(Instance(BaselineConfig, optional=True))
    )
    # After baseline, so that the configurations without the table keep their dict form.
    evaluation: EvaluationConfig | None = field(
        default=None, metadata=ranged(Instance(EvaluationConfig, optional=True))
    )
    _: KW_ONLY
    owner: InitVar[str] = "ExperimentConfig"

    def __post_init__(self, owner: str) -> None:
        check_fields(self, owner)
        if self.baseline is not None:
            for key in _MLAC_TABLES:
                if getattr(self, key) is not None:
                    expected = (
                        f"absent when [baseline] names a baseline ({self.baseline.algorithm}): "
                        "a baseline has no MLAC agent or curriculum"
                    )
                    fail(key, owner, expected, type_name(getattr(self, key)))
            return
        for key in _MLAC_TABLES:
            if getattr(self, key) is None:
                raise ValueError(
                    f"The {key!r} parameter of {owner} is required but missing (an MLAC "
                    "configuration has [agent] and [curriculum]; a baseline configuration has "
                    "[baseline] instead)."
                )
        self._check_memory_sizes(owner)

    @property
    def is_baseline(self) -> bool:
        """Whether the learner is a Stable-Baselines3 baseline (else the MLAC agent)."""
        return self.baseline is not None

    def _check_memory_sizes(self, owner: str) -> None:
        """k <= capacity of every memory at every phase and change (capacities change first)."""
        assert self.agent is not None and self.curriculum is not None  # checked by the caller
        k = {m: self.agent.memory(m).k for m in MEMORY_NAMES}
        cap = {m: self.agent.memory(m).capacity for m in MEMORY_NAMES}
        for i, ph in enumerate(self.curriculum.phases):
            k.update(ph.k)
            cap.update(ph.capacity)
            where = f"curriculum.phases.{i}"
            for m in MEMORY_NAMES:
                if k[m] <= cap[m]:
                    continue
                if m in ph.k:
                    expected = f"an int <= the {m} capacity ({cap[m]}) in phase {ph.name!r}"
                    fail(f"{where}.k.{m}", owner, expected, k[m])
                fail(f"{where}.capacity.{m}", owner, f"an int >= the {m} k ({k[m]})", cap[m])
            for j, ch in enumerate(ph.changes):
                cap.update(ch.capacity)
                for m, c in ch.capacity.items():
                    if k[m] > c:
                        expected = f"an int >= the {m} k ({k[m]}) in phase {ph.name!r}"
                        fail(f"{where}.changes.{j}.capacity.{m}", owner, expected, c)
