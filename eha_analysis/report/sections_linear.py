"""Report sections of the linear analysis, observer-pole study and sensitivity."""

from __future__ import annotations

from .blocks import Column, Equation, Figure, Items, Table, Text  # noqa: F401
from .context import Unavailable, require_module, section


def _pending(module: str, what: str):
    require_module(module)
    raise Unavailable(f"`{module}` exists, but {what} is not wired into the report yet.")


@section("linear", "Linear analysis: transfer functions, Bode, margins, natural frequency "
                   "versus stroke")
def build_linear(ctx):
    _pending("eha_analysis.linear", "the linear analysis")


@section("observer_poles", "Observer-pole study")
def build_observer_poles(ctx):
    _pending("eha_analysis.studies_observer", "the observer-pole study")


@section("sensitivity", "Compensator and depth sensitivity")
def build_sensitivity(ctx):
    _pending("eha_analysis.sensitivity", "the K_x and depth sensitivity")
