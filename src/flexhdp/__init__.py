"""flexhdp: flexible model-based reinforcement learning (Helmer, de Visser & van Kampen, AIAA 2018)."""

__version__ = "0.1.0"
