"""The mechanism descriptions the toolchain knows, by C prefix.

Each entry is ``module:ATTRIBUTE`` of a :class:`derive.mechanism.Mechanism`.
The first is the default (the paper's machine); its library lives in
``generated/``, every other one in ``generated/<name>/``.  Adding a machine
is a description module plus one line here.
"""

REGISTRY = {
    "fivebar": "hmgen.derive.mechanisms.fivebar:FIVEBAR",
    "fourbar": "hmgen.derive.mechanisms.fourbar:FOURBAR",
    "slidercrank": "hmgen.derive.mechanisms.slidercrank:SLIDER_CRANK",
    "sevenbar": "hmgen.derive.mechanisms.sevenbar:SEVENBAR",
}

DEFAULT = next(iter(REGISTRY))
