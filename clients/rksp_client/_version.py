"""The version of the rksp-client distribution."""

__version__ = "0.1.0"
