"""Controllers, called from the compiled kernel once per control period.

This module holds the discrete control laws (numba functions) and their settings.  The
kernel calls :func:`command` at the start of every control period with the sampled plant
state; the command it returns is applied by the PWM in the *next* period (one-sample
computation delay).

Open loop (this issue's modes):

* six-step: ``gains = [d]``, a fixed signed duty (-).
* FOC / three-leg: ``gains = [vd, vq]``, a fixed voltage vector (V) in the rotor frame,
  turned into phase voltages with the sampled electrical angle advanced by the delay
  (``1.5 T`` of rotation: one period of computation delay plus half a period of PWM).

Angles: with ``f_a`` in phase with ``sin(theta_e)``, the magnet's d axis lies at
``theta_e + pi`` (the flux linkage of phase a is ``-(ke/p) cos(theta_e)``), so Park uses
``theta_d = theta_e + pi`` and the back-EMF lies on +q.  Clarke is amplitude-invariant.
"""

from __future__ import annotations

import math

from ._jit import jit

__all__ = ["C_MODE", "C_ANGLE_COMP", "N_CPAR", "N_STATE", "park", "inv_park_abc"]

# ---- shared controller settings cpar ---------------------------------------------------
C_MODE, C_ANGLE_COMP = 0, 1
N_CPAR = 32
MODE_OPEN, MODE_CLOSED = 0, 1

# ---- controller state ------------------------------------------------------------------
CS_REF, CS_WREF, CS_CMD, CS_IQREF = 0, 1, 2, 3
N_STATE = 24

_SQ3_2 = 0.5 * math.sqrt(3.0)


@jit
def park(ia, ib, ic, theta_e):
    """Amplitude-invariant Clarke then Park on the d-axis angle theta_e + pi: (id, iq)."""
    al = (2.0 * ia - ib - ic) / 3.0
    be = (ib - ic) / math.sqrt(3.0)
    c = math.cos(theta_e + math.pi)
    s = math.sin(theta_e + math.pi)
    return c * al + s * be, -s * al + c * be


@jit
def inv_park_abc(vd, vq, theta_e):
    """Inverse Park (d axis at theta_e + pi) and inverse Clarke: phase voltages (va, vb, vc)."""
    c = math.cos(theta_e + math.pi)
    s = math.sin(theta_e + math.pi)
    al = c * vd - s * vq
    be = s * vd + c * vq
    return al, -0.5 * al + _SQ3_2 * be, -0.5 * al - _SQ3_2 * be


@jit
def reset(cs, cpar, gains, P):
    """Clear the controller state."""
    for k in range(cs.shape[0]):
        cs[k] = 0.0


@jit
def command(cs, cpar, gains, P, ia, ib, ic, w, theta_e, ref, k, cmd):
    """Sample the plant at period k and write the command for period k + 1 into ``cmd``.

    six-step: ``cmd[0]`` is the signed duty (-); FOC: ``cmd[0:3]`` the phase-voltage
    references (V) for the modulator.
    """
    scheme = int(P[13])
    T = P[7]
    p = P[5]
    cs[CS_REF] = ref
    if scheme == 0:
        cmd[0] = gains[0]
        cs[CS_CMD] = gains[0]
        return
    th = theta_e
    if cpar[C_ANGLE_COMP] > 0.5:
        th = theta_e + 1.5 * T * p * w
    va, vb, vc = inv_park_abc(gains[0], gains[1], th)
    cmd[0] = va
    cmd[1] = vb
    cmd[2] = vc
    cs[CS_CMD] = gains[1]


@jit
def record_values(cs):
    """(theta_ref, omega_ref, command, iq_ref) for the output channels."""
    return cs[CS_REF], cs[CS_WREF], cs[CS_CMD], cs[CS_IQREF]
