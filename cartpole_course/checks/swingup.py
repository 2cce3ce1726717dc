"""Checkers for the exercises of the swingup chapter."""

__all__ = []
