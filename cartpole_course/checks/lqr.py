"""Checkers for the exercises of the lqr chapter."""

__all__ = []
