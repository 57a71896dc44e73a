"""Subcommands of ``agb``: one module each, every module has ``register(sub, common)``."""
