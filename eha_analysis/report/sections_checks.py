"""Report sections of the theorem checks and Monte Carlo summary."""

from __future__ import annotations

from .blocks import Column, Equation, Figure, Items, Table, Text  # noqa: F401
from .context import Unavailable, require_module, section


def _pending(module: str, what: str):
    require_module(module)
    raise Unavailable(f"`{module}` exists, but {what} is not wired into the report yet.")


@section("theorems", "Theorem 1 and Theorem 2 checks")
def build_theorems(ctx):
    _pending("eha_analysis.theorems", "the theorem checks")


@section("montecarlo", "Monte Carlo summary")
def build_montecarlo(ctx):
    _pending("eha_analysis.montecarlo", "the Monte Carlo summary")
