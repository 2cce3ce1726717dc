"""Checkers for the exercises of the rewards chapter."""

__all__ = []
