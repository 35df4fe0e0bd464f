"""Movement phases of the paper's Table 1, numbered as the FMUs' `phase` (docs/fmu-variables.md)."""

CLIMB = 1
DESCEND = 2
PITCH_ROTATION = 3  # rotation about y
X_TRANSLATION = 4
ROLL_ROTATION = 5  # rotation about x
Y_TRANSLATION = 6
YAW_ROTATION = 7  # rotation about z
HOVER = 8  # the paper's "buoyancy"

NAMES = {
    CLIMB: "climb",
    DESCEND: "descend",
    PITCH_ROTATION: "pitch-rotation",
    X_TRANSLATION: "x-translation",
    ROLL_ROTATION: "roll-rotation",
    Y_TRANSLATION: "y-translation",
    YAW_ROTATION: "yaw-rotation",
    HOVER: "hover",
}
PHASES = tuple(NAMES)


def is_phase(value) -> bool:
    """Whether `value` is an integer movement phase 1..8.

    Parameters:
        value: the value.

    Returns:
        True when it is.
    """
    return isinstance(value, int) and not isinstance(value, bool) and CLIMB <= value <= HOVER
