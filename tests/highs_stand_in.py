"""Stand-ins for the Highs object a plan solves with, to inject solver faults."""

import time

import camcoord_rs as cc


class HighsStandIn:
    """Wraps the Highs object a plan solves with, forwarding everything; a test overrides ``run``
    (or an option) to make HiGHS slow, late or interrupted. ``returned`` collects the
    ``time.perf_counter()`` at which each ``run`` returned."""

    def __init__(self, h):
        self.h = h
        self.returned: list[float] = []

    def run(self):
        try:
            return self.h.run()
        finally:
            self.returned.append(time.perf_counter())

    def __getattr__(self, name):
        return getattr(self.h, name)


def stand_in_for_highs(monkeypatch, stand_in: type[HighsStandIn]) -> list[HighsStandIn]:
    """Make every solve use ``stand_in`` around its Highs object; the list collects them."""
    real_to_highs = cc.MilpModel.to_highs
    made: list[HighsStandIn] = []

    def to_highs(self, minimize=False):
        made.append(stand_in(real_to_highs(self, minimize)))
        return made[-1]

    monkeypatch.setattr(cc.MilpModel, "to_highs", to_highs)
    return made
