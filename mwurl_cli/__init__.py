"""mwurl: an experiment runner for Multiplicative Weight Update methods in tabular reinforcement learning."""

__version__ = "0.1.0"
