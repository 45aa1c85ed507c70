"""Physical parameters of the SAM and the closed-form facts that follow from them.

The planar mode frequencies are SPEC section 3's formula for the linearised planar double
pendulum with point masses:

    nu^2 = g m12 / (8 pi^2 m1 l1 l2) * (l12 +- sqrt(l12^2 - 4 m1 l1 l2 / m12))

with m12 = m1 + m2 and l12 = l1 + l2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from drake_systems.validation import check_nonnegative, check_positive


@dataclass
class PlatformGeometry:
    """The platform body as a solid box about its centre of mass (frame B)."""

    size_x: float = 1.2  # [m]
    size_y: float = 1.2  # [m]
    size_z: float = 0.5  # [m]

    def validate(self, prefix: str = "platform") -> None:
        for name in ("size_x", "size_y", "size_z"):
            check_nonnegative(f"{prefix}.{name}", getattr(self, name))


@dataclass
class SamParameters:
    """Masses, lengths and joint damping of the SAM double pendulum (SPEC section 1)."""

    m1: float = 18.5  # [kg] hook (point mass at the end of link 1)
    m2: float = 55.0  # [kg] platform with arm
    l1: float = 6.0  # [m] crane chain, suspension point to hook
    l2: float = 2.2  # [m] hook to platform centre of mass
    g: float = 9.81  # [m/s^2]
    joint1_damping: float = 0.5  # [N m s/rad] viscous damping of the suspension joint
    joint2_damping: float = 0.5  # [N m s/rad] viscous damping of the hook joint
    hook_spin_damping: float = 0.01  # [N m s/rad] damping of the hook spin / chain twist
    hook_axial_inertia: float = 0.05  # [kg m^2] hook inertia about the chain axis
    platform: PlatformGeometry = field(default_factory=PlatformGeometry)

    def validate(self, prefix: str = "plant") -> SamParameters:
        for name in ("m1", "m2", "l1", "l2", "g"):
            check_positive(f"{prefix}.{name}", getattr(self, name))
        for name in ("joint1_damping", "joint2_damping", "hook_spin_damping"):
            check_nonnegative(f"{prefix}.{name}", getattr(self, name))
        check_positive(f"{prefix}.hook_axial_inertia", self.hook_axial_inertia)
        self.platform.validate(f"{prefix}.platform")
        return self

    @property
    def platform_inertia_xx(self) -> float:
        """Platform moment of inertia about its x axis through the CoM [kg m^2]."""
        p = self.platform
        return self.m2 * (p.size_y**2 + p.size_z**2) / 12.0

    @property
    def platform_inertia_yy(self) -> float:
        """Platform moment of inertia about its y axis through the CoM [kg m^2]."""
        p = self.platform
        return self.m2 * (p.size_x**2 + p.size_z**2) / 12.0

    @property
    def platform_inertia_zz(self) -> float:
        """Platform moment of inertia about its z axis through the CoM [kg m^2]."""
        p = self.platform
        return self.m2 * (p.size_x**2 + p.size_y**2) / 12.0


def mode_frequencies_hz(m1: float, m2: float, l1: float, l2: float, g: float = 9.81):
    """(nu_slow, nu_fast) [Hz] of the linearised planar point-mass double pendulum (SPEC 3)."""
    for name, value in (("m1", m1), ("m2", m2), ("l1", l1), ("l2", l2), ("g", g)):
        check_positive(name, value)
    m12 = m1 + m2
    l12 = l1 + l2
    factor = g * m12 / (8.0 * math.pi**2 * m1 * l1 * l2)
    root = math.sqrt(l12**2 - 4.0 * m1 * l1 * l2 / m12)
    return math.sqrt(factor * (l12 - root)), math.sqrt(factor * (l12 + root))


def cutoff_from_modes_hz(nu_slow_hz: float, nu_fast_hz: float) -> float:
    """SPEC section 4's rule: the filter cut-off half-way between the two modes [Hz]."""
    check_positive("nu_slow_hz", nu_slow_hz)
    check_positive("nu_fast_hz", nu_fast_hz)
    if nu_fast_hz <= nu_slow_hz:
        raise ValueError(
            f"nu_fast_hz = {nu_fast_hz!r} must be above nu_slow_hz = {nu_slow_hz!r}"
        )
    return 0.5 * (nu_slow_hz + nu_fast_hz)


def model_cutoff_hz(params: SamParameters) -> float:
    """The cut-off [Hz] from SPEC's rule with the mode frequencies of the model formula."""
    return cutoff_from_modes_hz(*mode_frequencies_hz(params.m1, params.m2, params.l1, params.l2,
                                                     params.g))


def tau_from_cutoff(cutoff_hz: float) -> float:
    """Low-pass time constant tau = 1/(2 pi nu_c) [s] for a cut-off nu_c [Hz]."""
    check_positive("cutoff_hz", cutoff_hz)
    return 1.0 / (2.0 * math.pi * cutoff_hz)
