"""RMR: a declarative language and toolchain for programming robot fleets."""

__version__ = "0.1.0"
