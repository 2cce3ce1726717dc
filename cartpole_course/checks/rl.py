"""Checkers for the exercises of the rl chapter."""

__all__ = []
