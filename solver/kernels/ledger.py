"""Slots of the energy ledger (LS-DYNA glstat-like), one float64 array shared by all kernels.

Every kernel adds the work it books to its slot; the balance checked by the guard is
``KINETIC + INTERNAL + VISCOUS + HOURGLASS + CONTACT + ERODED + DRAWIN_FRICTION
= KINETIC_0 + EXTERNAL`` (PHYSICS.md section 3). All values in J; per radian for the
axisymmetric subsystems is converted by the caller (multiply by 2 pi).
"""

KINETIC = 0  # set by the driver at whole steps
INTERNAL = 1  # stress power of tissue and laminate (elastic + plastic + damage)
VISCOUS = 2  # artificial bulk viscosity q work
HOURGLASS = 3  # hourglass-control work
CONTACT = 4  # penalty contact (stored + dissipated)
ERODED = 5  # projectile erosion: kinetic energy lost minus work done on the target
DRAWIN_FRICTION = 6  # frictional draw-in slip of the laminate
EXTERNAL = 7  # work of external loads
N_SLOTS = 8

NAMES = (
    "kinetic",
    "internal",
    "viscous",
    "hourglass",
    "contact",
    "eroded",
    "drawin_friction",
    "external",
)
