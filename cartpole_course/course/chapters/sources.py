"""The numbers the seed documents print, transcribed once (the chapters compare ours with these).

Each constant names its document and where in it the number stands. A test
(``tests/test_chapters.py``) reads the documents in ``../shared/seeds/`` and
checks the transcriptions digit for digit when the documents are at hand.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["REPORT001", "REPORT001_TABLE1", "REPORT002", "REPORT002_TABLE1", "SEEDS", "seed_text"]

#: Where the seed documents are: ``../shared/seeds/`` next to the repository.
SEEDS = Path(__file__).resolve().parents[4] / "shared" / "seeds"

#: Report 001, section 3.1 ("average reward" of the default and random policies, 200 -> 500 test),
#: and section 3.3 (Algorithm 1: good policies by episode ~400 and ~800, test return ~333).
REPORT001 = {"random_average": 84.0, "trained_average": 500.0, "train200_test500_average": 500.0,
             "balance_learned_x0_0": 400, "balance_learned_x0_m1": 800, "balance_test_return": 333.0,
             "balance_test_length": 500}

#: Report 001, Table 1: reward -> (largest speed reached (m/s), mean test episode length of 1000).
REPORT001_TABLE1 = {"oscillation": (3.2691169, 431.75), "oscillation_v2": (2.0707452, 680.73)}

#: Report 002, section 3.1 (the random policy "does not actually go above 110", the trained policy's 500, 30 runs)
#: and section 3.3 (the slide task's speed near 1.5 m/s).
REPORT002 = {"random_at_most": 110.0, "trained_test_average": 500.0, "runs": 30, "slide_speed": 1.5}

#: Report 002, Table 1: training episodes -> ([(mean, std) of agents 1, 2, 3], average across agents).
#: Trained on 200-step episodes, tested on 500 steps.
REPORT002_TABLE1 = {
    200: ([(413.09, 6.68), (496.99, 0.93), (210.39, 2.19)], 364.49),
    300: ([(411.09, 10.99), (211.31, 1.24), (500.00, 0.00)], 374.13),
    500: ([(489.80, 2.93), (500.00, 0.00), (267.18, 1.90)], 418.99),
}

_FILES = {"000": "000_5f89d8705ce699a9.txt", "001": "001_82b8a3e9b133e4ba.txt", "002": "002_6cfc0f907bec38b6.txt",
          "003": "003_fb0187759cb1ca0d.txt", "004": "004_fdbb7bde004c6fe5.txt"}


def seed_text(name: str) -> str | None:
    """The text of seed document ``name`` ("000" ... "004"), or None when it is not at hand."""
    if name not in _FILES:
        raise ValueError(f"unknown seed document {name!r}; known: {sorted(_FILES)}")
    path = SEEDS / _FILES[name]
    return path.read_text(encoding="utf-8") if path.exists() else None
