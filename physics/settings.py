"""The solver's default settings, without Taichi: the config loader (``runner.config``)
reads them as the defaults of ``[physics]``, and ``cpg validate`` / ``cpg show`` must not
import Taichi. ``physics.api`` takes them as its defaults."""

from physics.model import BUILD_DEFAULTS

FRICTION_MAX = 1e6  # "maximum friction" (ODE's dInfinity): no slipping at any load
DEFAULT_ITERATIONS = 20  # PGS sweeps of a step the direct solve does not settle (docs/physics.md)
DEFAULT_BETA = 0.2  # Baumgarte factor: fraction of the penetration removed per step
DEFAULT_SLOP = 5e-4  # m (and rad for limits): penetration left uncorrected, against jitter
DEFAULT_CFM = 1e-9  # row regularisation (keeps redundant contact rows well posed)
DEFAULT_CONTACT_MARGIN = 2e-3  # m: candidate points this close to the ground are contact rows
DEFAULT_SPECULATIVE_CONTACTS = True  # also points that one free step would bring within the margin
FRICTION_MODELS = ("cone", "box")  # |lambda_t| <= mu lambda_n, or <= mu dt (ODE's default)
DEFAULT_FRICTION_MODEL = "cone"
# ODE's CFM of the friction rows (its units: the row's impulse compliance is this / dt); 0:
# rigid friction rows. ODE's fixtures use 1e-5, and their gaits need it (docs/physics.md).
DEFAULT_FRICTION_CFM = 0.0
DEFAULT_SPECULATIVE_LIMITS = True  # limit rows within 0.05 rad of a stop, or one step from it
DEFAULT_MAX_CONTACTS = 64
GRAVITY = -9.81  # m/s^2 along the world z (Sect. 5)
DEFAULT_ARMATURE = BUILD_DEFAULTS["joint_armature"]  # kg m^2 per actuated hinge
