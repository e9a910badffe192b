"""Pure dynamics: the reduced thesis model, the Newton-Euler model, rotors, ground."""

from .rotors import mixer, inverse_mixer, rotor_speeds  # noqa: F401
from .dynamics import (reduced_dynamics, newton_euler_dynamics, observe,  # noqa: F401
                       rotation_matrix)
