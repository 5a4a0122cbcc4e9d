"""cdmp: certificate files, the independent checker, reports and the `cdmp` command."""

__version__ = "0.1.0"
