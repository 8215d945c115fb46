"""The engine's codes: element types, the slots of an element's parameter row, the asperity
contact law's constants and the status codes (plain integers and floats, read by the compiled
kernels as compile-time constants).

An element's row (``CompiledChain.epar[e]``, NPAR slots) is filled by the element itself
(:meth:`seal_monitor.physics.elements.Element.engine_row`); the P_* names below say what
each slot holds for each element type. P_S (the static force) is common to all types.
"""

from __future__ import annotations

# Element types.
LINEAR = 0  # spring + viscous damper, axial and tilt (springs, O-ring elasticity)
FRICTION = 1  # Coulomb friction with sticking: pre-slip stiffness in series with a slider
CONTACT = 2  # unilateral seat or stop, Hunt-Crossley contact law
GAS_FILM = 3  # Maxwell-Zener gas film with gap-dependent coefficients + asperity contact
LIQUID_FILM = 4  # Kelvin-Voigt liquid film with gap-dependent stiffness and damping

NPAR = 16

# LINEAR parameters
P_K = 0  # axial stiffness [N/m]
P_D = 1  # axial damping [N s/m]
P_KA = 2  # tilt stiffness [N m/rad]
P_DA = 3  # tilt damping [N m s/rad]
P_S = 15  # static (preload) force carried by the element at equilibrium [N], every type

# FRICTION parameters
P_KB = 0  # pre-slip (bristle) stiffness [N/m]
P_R = 1  # slip force [N]

# CONTACT parameters: penetration p = side * c + offset [m]
P_KC = 0  # contact stiffness [N/m]
P_CHI = 1  # Hunt-Crossley damping [N s/m^2] (force = k p + chi p dp/dt)
P_SIDE = 2  # +1 closes under compression (a seat), -1 closes under extension (a stop)
P_OFF = 3  # penetration at c = 0 [m]

# GAS_FILM parameters
P_H0 = 0  # equilibrium gap [m]
P_RO = 1  # outer face radius [m]
P_RI = 2  # inner face radius [m]
P_SIG = 3  # combined rms roughness sigma [m]
P_KE = 4  # asperity contact coefficient K'E' [Pa] (Greenwood-Tripp)
P_KAS = 5  # static tilt stiffness [N m/rad]
P_DKA = 6  # tilt stiffness increase to the locked-gas limit [N m/rad]
P_TAUA = 7  # tilt relaxation time [s]
P_HFLOOR = 8  # smallest gap used in the film laws [m]

# LIQUID_FILM parameters: h = h_ref - c; F = S (h_ref/h)^n_k ; D = d_ref (h_ref/h)^n_d
P_LHREF = 0
P_LNK = 1
P_LDREF = 2
P_LND = 3
P_LHMIN = 4

# Greenwood-Tripp F_5/2 fit (Arnell): F(x) = GT_A (4 - x)^GT_B for x < 4.
GT_A = 4.4086e-5
GT_B = 6.804
GT_X = 4.0

# Quadrature over the face for asperity contact.
N_RQ = 3
N_TQ = 16

STATUS_OK = 0
STATUS_STEP_UNDERFLOW = 1
STATUS_NONFINITE = 2
STATUS_TOO_MANY_STEPS = 3
STATUS_BAD_INPUT = 4  # a non-finite input sample: nothing advanced
