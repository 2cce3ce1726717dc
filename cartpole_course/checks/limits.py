"""Checkers for the exercises of the limits chapter."""

__all__ = []
