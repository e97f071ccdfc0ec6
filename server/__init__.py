"""Taiso: a community server for group exercise games for older adults."""

__version__ = "0.1.0"
