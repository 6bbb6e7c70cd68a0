"""Model structures. A model is one module exposing:

    NAME                      the name a ship file gives in `model = "..."`
    PARAMETERS                {section: (parameter names, ...)} the ship file must give
    OPTIONAL (optional)       {section: (names, ...)} that default to 0 when absent
    body_accelerations(P, s)  SI (u_dot, v_dot, p_dot, r_dot) from params and state
    validate_state(P, s)      list of messages naming singular fields (concrete values)

Kinematics and actuators are shared (jaxship.dynamics), so a model states only
its hydrodynamics and rigid-body coupling. Register a new module in MODELS.
"""

from jaxship.models import blanke_jensen, linear, son_nomoto

MODELS = {son_nomoto.NAME: son_nomoto, linear.NAME: linear, blanke_jensen.NAME: blanke_jensen}


def register(module):
    """Make a model module available to ship files by its NAME."""
    MODELS[module.NAME] = module
    return module


def get(name):
    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(f"unknown model {name!r}; known models: {sorted(MODELS)}") from None
