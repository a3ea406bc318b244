"""drake_push: cooperative pushing by mobile robots with task-oriented contact optimisation."""

__version__ = "0.1.0"
