"""Checkers for the exercises of the linearisation chapter."""

__all__ = []
