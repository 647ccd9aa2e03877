"""Options the two mbsim command lines share (``simulate`` and the vehicle's ``ride``): parsed
without loading the solver; checked against the built model once it exists."""

from __future__ import annotations

import argparse

from bushride.schema import InputError


def parameter_names(text: str) -> tuple[str, ...]:
    """``--sensitivity``: a comma list of parameter or group names (checked against the model
    once it is built, :func:`checked_parameters`)."""
    names = tuple(x.strip() for x in str(text).split(","))
    if not all(names) or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"{text!r}: give distinct names separated by commas")
    return names


def checked_parameters(eq, names, method=None):
    """The :class:`mbsim.sensitivity.SensitivityParameters` of ``--sensitivity`` for the
    equations ``eq``; an unknown name or a method other than radau5 is an input error."""
    from mbsim.integrate import Method
    from mbsim.parameters import ParameterError
    from mbsim.sensitivity import SensitivityParameters
    if method is not None and method is not Method.RADAU5:
        raise InputError(f"--sensitivity: needs --method radau5, the integrator is {method.value}")
    try:
        return SensitivityParameters(eq, names)
    except ParameterError as exc:
        raise InputError(f"--sensitivity {','.join(names)}: {exc}") from None
