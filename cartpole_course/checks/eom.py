"""Checkers for the exercises of the eom chapter."""

__all__ = []
