"""The model contract and the one registry of model structures.

A model is ONE module in jaxship/models/ whose header states its state, inputs,
units, signs and the equations it implements. Ship data (coefficients) lives
apart, in TOML ship files (jaxship/ships/). Every tool (simulate and its
backends, manoeuvres, linearisation, Monte-Carlo, sensitivity, identification)
reads a model only through the hooks below, so adding a model means one module
plus one ship file, and `register(module)`.

Required hooks
--------------
    NAME                        the name a ship file gives in `model = "..."`
    PARAMETERS                  {section: (names, ...)} that a ship file must give
    body_accelerations(P, s)    SI (u_dot, v_dot, p_dot, r_dot) from the params
                                dict P and a State s (kinematics and actuators
                                are shared: jaxship.dynamics adds them)
    validate_state(P, s)        list of messages naming the fields that make the
                                model singular (concrete scalar values)

Optional hooks (the accessors below give the default when a model has none)
---------------------------------------------------------------------------
    OPTIONAL                    {section: (names, ...)} that default to 0
    validate_params(P)          list of messages for values the model cannot use
    BOUNDS                      {name: Bound(lo, hi, lo_closed, hi_closed)}: the box of
                                each parameter that validate_params asks for (C_1 > 0,
                                w_P0 in [0, 1)); a fit keeps its free coefficients inside
                                it. Checked by register (known names, lo < hi).
    FAST                        FastForm(prepare, body_accelerations): the same
                                accelerations rewritten for batched throughput
                                (constants folded once per rollout, elementwise
                                over any batch shape). Used by backend="fast"
                                and checked against body_accelerations by the
                                backend tests. Without it the fast backend runs
                                body_accelerations itself.
    linear_prime(P, s, include_rudder_inflow=True)
                                prime (M 3x3, F 3x5, G 3, U) of seed eq. 40-42 at
                                straight running, for linearize(method="analytic")
    IDENTIFICATION              IdentificationHints: the default free set and the
                                terms no trial can separate (exact products)
    ASTERN_THRUST, ASTERN_REASON
                                whether a crash stop can be simulated, and if not
                                why (a str with {model} for the model's name)
"""

from __future__ import annotations

from typing import Callable, NamedTuple

REQUIRED = ("NAME", "PARAMETERS", "body_accelerations", "validate_state")


class FastForm(NamedTuple):
    """A model's accelerations rewritten for speed.

    prepare(P) -> constants: run once per rollout, outside the time loop (fold
    coefficients, invert a constant mass matrix). body_accelerations(constants,
    s, sincos) -> (u_dot, v_dot, p_dot, r_dot) SI, elementwise over the state's
    batch shape; sincos(x) -> (sin x, cos x) is the backend's trigonometry.
    """

    prepare: Callable
    body_accelerations: Callable


class Redundancy(NamedTuple):
    """A parameter that enters only in exact products with its partners."""

    partners: tuple
    reason: str


class IdentificationHints(NamedTuple):
    """What identification needs to know about a model.

    free_sections: the ship-file sections freed by default (hydrodynamic
    coefficients, not particulars or actuators). skip_zero: leave out terms
    that are 0 in the ship file (the structure then has no such term).
    redundant: {name: Redundancy}; a name is fixed when all its partners are free.
    """

    free_sections: tuple
    skip_zero: bool = False
    redundant: dict = {}


class Bound(NamedTuple):
    """A parameter's physical range: lo < value < hi (None = open-ended); lo_closed /
    hi_closed make that end <= instead of <."""

    lo: float | None = None
    hi: float | None = None
    lo_closed: bool = False
    hi_closed: bool = False

    def text(self, name) -> str:
        """'C_1 > 0', 'w_P0 in [0, 1)', 'zeta_roll >= 0'."""
        if self.lo is not None and self.hi is not None:
            return f"{name} in {'[' if self.lo_closed else '('}{self.lo:g}, {self.hi:g}{']' if self.hi_closed else ')'}"
        if self.lo is not None:
            return f"{name} {'>=' if self.lo_closed else '>'} {self.lo:g}"
        if self.hi is not None:
            return f"{name} {'<=' if self.hi_closed else '<'} {self.hi:g}"
        return f"{name} unbounded"


MODELS: dict = {}


def check_contract(module):
    """Raise TypeError naming the missing required hooks of a model module."""
    missing = [h for h in REQUIRED if not hasattr(module, h)]
    if missing:
        raise TypeError(f"model module {getattr(module, '__name__', module)!r} lacks the required hook(s) "
                        f"{missing}; see jaxship.models (the model contract)")
    for section, names in {**module.PARAMETERS, **getattr(module, "OPTIONAL", {})}.items():
        if not isinstance(names, tuple):
            raise TypeError(f"model {module.NAME!r}: section [{section}] must list its parameter names as a tuple")
    known = {n for table in (module.PARAMETERS, getattr(module, "OPTIONAL", {})) for names in table.values()
             for n in names}
    for name, b in getattr(module, "BOUNDS", {}).items():
        if name not in known:
            raise TypeError(f"model {module.NAME!r}: BOUNDS names {name!r}, which is not one of its parameters")
        if not isinstance(b, Bound) or (b.lo is not None and b.hi is not None and not b.lo < b.hi):
            raise TypeError(f"model {module.NAME!r}: BOUNDS[{name!r}] = {b!r} must be a Bound with lo < hi")
    return module


def register(module):
    """Make a model module available to ship files by its NAME (after checking the contract)."""
    check_contract(module)
    MODELS[module.NAME] = module
    return module


def get(name):
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown model {name!r}; known models: {sorted(MODELS)}") from None


# --- accessors for the optional hooks ---------------------------------------

def fast_form(model) -> FastForm | None:
    return getattr(model, "FAST", None)


def identification_hints(model) -> IdentificationHints:
    hints = getattr(model, "IDENTIFICATION", None)
    if hints is None:   # no hints: every section that is not particulars, mass or an actuator
        skip = {"particulars", "mass", "steering", "shaft"}
        hints = IdentificationHints(tuple(s for s in model.PARAMETERS if s not in skip), skip_zero=True)
    return hints


def default_free(ship) -> list:
    """The default free parameters of a ship: its model's free sections, in file order."""
    hints = identification_hints(ship.model)
    names = [n for n in ship.params if ship.groups.get(n) in hints.free_sections]
    if hints.skip_zero:
        names = [n for n in names if float(ship.params[n]) != 0.0]
    return names


def redundant_terms(ship, names) -> dict:
    """{name: reason} for the names among `names` that the trials cannot separate
    from their (also free) partners; fix them at their file values."""
    names = list(names)
    table = identification_hints(ship.model).redundant
    return {n: r.reason for n, r in table.items() if n in names and all(q in names for q in r.partners)}


def parameter_bounds(model) -> dict:
    """{name: Bound}: the physical ranges the model declares (BOUNDS; none by default)."""
    return dict(getattr(model, "BOUNDS", {}))


def has_astern_thrust(model) -> bool:
    return bool(getattr(model, "ASTERN_THRUST", False))


GENERIC_ASTERN_REASON = ("the {model} model does not declare astern thrust (ASTERN_THRUST = True), "
                         "so a stopping or crash-stop trial cannot be simulated with it")


def astern_reason(model) -> str:
    return getattr(model, "ASTERN_REASON", GENERIC_ASTERN_REASON).format(model=model.NAME)


def linear_prime(model):
    """The model's analytic linear form (linear_prime hook), or None."""
    return getattr(model, "linear_prime", None)


from jaxship.models import blanke_jensen, linear, mmg, son_nomoto  # noqa: E402  (they import the types above)

for _module in (son_nomoto, linear, blanke_jensen, mmg):
    register(_module)
