"""Discrete controllers of the cascade, called from the compiled kernel every control period.

The laws are written once, here, as pure functions of (state, settings, measurement) that
return the new state: the kernel keeps the state in a tuple, so a control step costs no
array traffic.  Sampling is at the PWM rate by default; the kernel applies the command
computed at sample k during period k + 1 (one-sample computation delay, as on a
microcontroller).  Outer loops may run every ``n`` periods.

**PID (position), derivative on the measurement with a first-order filter**, backward
Euler (Astrom & Hagglund, *Advanced PID Control*, 2006, sec. 3.3 and 13.3)::

    e[k]  = r[k] - y[k]
    D[k]  = Tf/(Tf + Ts) D[k-1] - kd/(Tf + Ts) (y[k] - y[k-1])      (no derivative kick)
    I[k]  = I[k-1] + ki Ts e[k]        (only while not saturated in the direction of e)
    u[k]  = sat(kp e[k] + I[k] + D[k], -u_max, u_max)

**PI (speed, currents)**, the backward form the linear design of :mod:`bldc_course.linear`
assumes (its margins hold for exactly this law)::

    I[k] = I[k-1] + ki Ts e[k];   u[k] = sat(kp e[k] + I[k])

Anti-windup is *clamping* (conditional integration): the integrator is frozen while the
output is saturated and the error would drive it further.  Chosen over back-calculation
because it has no extra time constant to tune, and the saturations here (speed limit,
duty limit 1, current limit, voltage limit) are hard limits that every loop meets during
a large position step.

Schemes:

* six-step: position PID -> speed reference (rad/s, +-w_max) -> speed PI -> signed duty
  (-1..1) -> Hall commutation in the inverter.
* FOC: position PID -> speed PI -> q-current reference (+-i_max, i_d ref = 0) -> d and q
  current PIs -> (vd, vq), limited to the SVPWM linear range |v| <= Vdc/sqrt(3) ->
  inverse Park with the angle advanced by the 1.5 periods of delay -> modulator.

Angles: with ``f_a`` in phase with ``sin(theta_e)`` the magnet's d axis lies at
``theta_e + pi`` (the flux linkage of phase a is ``-(ke/p) cos(theta_e)``), so Park uses
``theta_d = theta_e + pi`` and the back-EMF lies on +q.  Clarke is amplitude-invariant.

Open loop: six-step ``gains = [d]``, FOC ``gains = [vd, vq]`` (V).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit, jit_inline

__all__ = [
    "pid_step",
    "pi_step",
    "park",
    "inv_park_abc",
    "clarke",
    "inv_clarke",
    "rotate",
    "inv_rotate",
    "CPAR_NAMES",
    "N_CPAR",
    "N_STATE",
    "STATE_NAMES",
    "pid_reference",
    "pi_reference",
]

# ---- shared controller settings cpar (names and units: CPAR_NAMES) ---------------------
C_MODE, C_ANGLE_COMP = 0, 1
C_W_KP, C_W_KI, C_W_MAX, C_U_MAX = 2, 3, 4, 5
C_I_KP, C_I_KI, C_V_MAX = 6, 7, 8
C_TF, C_N_POS, C_N_SPD = 9, 10, 11
C_ENC_BITS, C_SPEED_SENSOR, C_TF_SPEED = 12, 13, 14
N_CPAR = 15
CPAR_NAMES = (
    "mode (0 open, 1 closed position loop, 2 speed loop alone)",
    "angle compensation (0/1)",
    "speed PI kp (duty s/rad or A s/rad)",
    "speed PI ki (duty/rad or A/rad)",
    "speed reference limit w_max (rad/s)",
    "speed PI output limit (duty or A)",
    "current PI kp (V/A)",
    "current PI ki (V/(A s))",
    "voltage limit (V)",
    "position PID derivative filter Tf (s)",
    "position loop every n periods (-)",
    "speed loop every n periods (-)",
    "encoder bits (0 ideal)",
    "speed sensor (0 ideal, 1 encoder difference, 2 Hall edges)",
    "speed measurement filter time constant (s)",
)
MODE_OPEN, MODE_CLOSED, MODE_SPEED = 0, 1, 2

# ---- controller state (a tuple in the kernel) ---------------------------------------------
STATE_NAMES = (
    "pid_I",
    "pid_D",
    "y_prev",
    "spd_I",
    "id_I",
    "iq_I",
    "w_ref",
    "u_spd",
    "theta_ref",
    "command",
)
N_STATE = len(STATE_NAMES)
#: Indices of the state entries the kernel records.
S_W_REF, S_U_SPD, S_THETA_REF, S_COMMAND = 6, 7, 8, 9

_SQ3_2 = 0.5 * math.sqrt(3.0)


@jit
def pid_step(I, D, y_prev, r, y, kp, ki, kd, Tf, Ts, umax):
    """One step of the position PID (law in the module docstring).

    Parameters
    ----------
    I, D : float
        Integrator and filtered-derivative states (output units, rad/s here).
    y_prev : float
        Previous measurement (rad).
    r, y : float
        Reference and measurement (rad).
    kp, ki, kd : float
        Gains (1/s, 1/s^2, -).
    Tf : float
        Derivative filter time constant (s); 0 for an unfiltered derivative.
    Ts : float
        Sample time (s).
    umax : float
        Output limit (rad/s), symmetric.

    Returns
    -------
    tuple
        ``(u, I, D)``: output, new integrator, new filtered derivative.
    """
    e = r - y
    D = (Tf * D - kd * (y - y_prev)) / (Tf + Ts)
    In = I + ki * Ts * e
    v = kp * e + In + D
    if (v > umax and e > 0.0) or (v < -umax and e < 0.0):
        In = I
    u = min(max(kp * e + In + D, -umax), umax)
    return u, In, D


@jit
def pi_step(I, r, y, kp, ki, Ts, umax):
    """One step of a PI with clamping anti-windup (law in the module docstring).

    Parameters
    ----------
    I : float
        Integrator state (output units).
    r, y : float
        Reference and measurement.
    kp, ki : float
        Gains (output per input unit, and per input unit and second).
    Ts : float
        Sample time (s).
    umax : float
        Output limit, symmetric.

    Returns
    -------
    tuple
        ``(u, I)``: output and new integrator.
    """
    e = r - y
    In = I + ki * Ts * e
    v = kp * e + In
    if (v > umax and e > 0.0) or (v < -umax and e < 0.0):
        In = I
    u = min(max(kp * e + In, -umax), umax)
    return u, In


@jit
def clarke(ia, ib, ic):
    """Amplitude-invariant Clarke transform: ``(alpha, beta)`` of the phase quantities
    ``ia``, ``ib``, ``ic`` (same unit)."""
    return (2.0 * ia - ib - ic) / 3.0, (ib - ic) / math.sqrt(3.0)


@jit
def inv_clarke(alpha, beta):
    """Inverse of :func:`clarke` for a zero-sum set: the phase quantities ``(a, b, c)``
    of ``alpha``, ``beta`` (same unit)."""
    return alpha, -0.5 * alpha + _SQ3_2 * beta, -0.5 * alpha - _SQ3_2 * beta


@jit
def rotate(alpha, beta, cos_d, sin_d):
    """Park's rotation: the ``(d, q)`` components of ``(alpha, beta)`` on a d axis at
    the angle whose cosine and sine are ``cos_d``, ``sin_d`` (same unit as alpha,
    beta). The angle's cos/sin come in so that one pair serves both directions."""
    return cos_d * alpha + sin_d * beta, -sin_d * alpha + cos_d * beta


@jit
def inv_rotate(d, q, cos_d, sin_d):
    """Inverse of :func:`rotate`: ``(alpha, beta)`` of the rotor-frame ``(d, q)``
    with the d axis at the angle of cosine ``cos_d`` and sine ``sin_d``."""
    return cos_d * d - sin_d * q, sin_d * d + cos_d * q


@jit
def park(ia, ib, ic, theta_e):
    """Clarke of ia, ib, ic, then Park on the d axis at electrical angle theta_e + pi (rad).

    Returns (d, q) in the unit of the phase quantities.
    """
    al, be = clarke(ia, ib, ic)
    return rotate(al, be, math.cos(theta_e + math.pi), math.sin(theta_e + math.pi))


@jit
def inv_park_abc(vd, vq, theta_e):
    """Inverse Park of (vd, vq) with the d axis at theta_e + pi (rad), then inverse Clarke.

    Returns the phase quantities (va, vb, vc) in the unit of vd, vq.
    """
    al, be = inv_rotate(vd, vq, math.cos(theta_e + math.pi), math.sin(theta_e + math.pi))
    return inv_clarke(al, be)


@jit_inline
def step(cs, c, scheme, T, p, g, i, w, theta_e, theta_m_meas, ref, k):
    """The whole controller for one sample.

    Parameters
    ----------
    cs : tuple
        Controller state (``STATE_NAMES``).
    c : tuple
        Settings (``CPAR_NAMES``, :func:`settings`).
    scheme : int
        0 six-step, 1 FOC.
    T : float
        Control period (s).
    p : float
        Pole pairs.
    g : (float, float, float)
        The candidate's gains (position PID kp (1/s), ki (1/s^2), kd (-)) or open-loop
        command (six-step duty; FOC vd, vq (V)).
    i : (float, float, float)
        Sampled phase currents (A).
    w : float
        Speed as measured (rad/s).
    theta_e : float
        Electrical angle (rad).
    theta_m_meas : float
        Measured mechanical angle (rad).
    ref : float
        Reference (rad; rad/s for the speed loop alone).
    k : int
        Sample number.

    Returns
    -------
    tuple
        ``(state, cmd)``: six-step ``cmd[0]`` is the signed duty (-); FOC ``cmd`` the
        phase-voltage references (V) for the modulator.
    """
    g0, g1, g2 = g
    ia, ib, ic = i
    pid_I, pid_D, y_prev, spd_I, id_I, iq_I, w_ref, u_spd, _r, _cmd = cs
    if k == 0:
        y_prev = theta_m_meas
    if c[C_MODE] < 0.5:
        if scheme == 0:
            return (pid_I, pid_D, y_prev, spd_I, id_I, iq_I, w_ref, u_spd, ref, g0), (g0, 0.0, 0.0)
        th = theta_e
        if c[C_ANGLE_COMP] > 0.5:
            th = theta_e + 1.5 * T * p * w
        return (pid_I, pid_D, y_prev, spd_I, id_I, iq_I, w_ref, u_spd, ref, g1), inv_park_abc(
            g0, g1, th
        )
    npos = int(c[C_N_POS])
    nspd = int(c[C_N_SPD])
    if c[C_MODE] > 1.5:
        w_ref = ref  # speed loop alone (stage 1): the reference is a speed (rad/s)
    elif k % npos == 0:
        w_ref, pid_I, pid_D = pid_step(
            pid_I, pid_D, y_prev, ref, theta_m_meas, g0, g1, g2, c[C_TF], npos * T, c[C_W_MAX]
        )
        y_prev = theta_m_meas
    if k % nspd == 0:
        wkp = c[C_W_KP]
        wki = c[C_W_KI]
        if c[C_MODE] > 1.5:
            wkp = g0  # stage 1: each candidate carries its own speed PI gains
            wki = g1
        u_spd, spd_I = pi_step(spd_I, w_ref, w, wkp, wki, nspd * T, c[C_U_MAX])
    if scheme == 0:
        cmd = (u_spd, 0.0, 0.0)
        return (pid_I, pid_D, y_prev, spd_I, id_I, iq_I, w_ref, u_spd, ref, u_spd), cmd
    # one cos/sin pair serves Park at theta_e and inverse Park at theta_e + delta
    co = math.cos(theta_e + math.pi)
    si = math.sin(theta_e + math.pi)
    al, be = clarke(ia, ib, ic)
    i_d, i_q = rotate(al, be, co, si)
    vmax = c[C_V_MAX]
    vd, id_In = pi_step(id_I, 0.0, i_d, c[C_I_KP], c[C_I_KI], T, vmax)
    # q gets what the d axis leaves of the voltage circle
    vq_max = math.sqrt(max(vmax * vmax - vd * vd, 0.0))
    vq, iq_In = pi_step(iq_I, u_spd, i_q, c[C_I_KP], c[C_I_KI], T, vq_max)
    if c[C_ANGLE_COMP] > 0.5:
        dl = 1.5 * T * p * w
        if abs(dl) < 0.2:  # series to 1e-10: the delay angle is a few degrees
            d2 = dl * dl
            cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 / 720.0))
            sd = dl * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0)))
        else:
            cd = math.cos(dl)
            sd = math.sin(dl)
        co, si = co * cd - si * sd, si * cd + co * sd
    al, be = inv_rotate(vd, vq, co, si)
    return (pid_I, pid_D, y_prev, spd_I, id_In, iq_In, w_ref, u_spd, ref, vq), inv_clarke(al, be)


@jit_inline
def settings(cpar):
    """The settings array ``cpar`` (``CPAR_NAMES``) as the tuple :func:`step` reads
    (a tuple: a control step then moves no arrays)."""
    return (cpar[0], cpar[1], cpar[2], cpar[3], cpar[4], cpar[5], cpar[6], cpar[7],
            cpar[8], cpar[9], cpar[10], cpar[11], cpar[12], cpar[13], cpar[14])  # fmt: skip


@jit_inline
def sensors(c):
    """The sensors' settings from the settings tuple ``c``: ``(q_enc, speed_sensor,
    tf_speed)``, the encoder quantum (rad, 0 ideal), the speed sensor (0 ideal, 1 encoder
    difference, 2 Hall edges) and the encoder speed filter's time constant (s)."""
    enc_bits = int(c[C_ENC_BITS])
    q_enc = 2.0 * math.pi / 2.0**enc_bits if enc_bits > 0 else 0.0
    return q_enc, int(c[C_SPEED_SENSOR]), c[C_TF_SPEED]


@jit_inline
def encoder_angle(theta_m, q_enc):
    """The encoder's reading (rad) of the mechanical angle ``theta_m`` (rad): rounded
    to its quantum ``q_enc`` (rad; 0 is an ideal encoder)."""
    if q_enc > 0.0:
        return math.floor(theta_m / q_enc + 0.5) * q_enc
    return theta_m


@jit_inline
def sense(sens, sensor, T, p, w, theta_e, t, edges):
    """The measurements the controller samples at time ``t``.

    Parameters
    ----------
    sens : (float, float)
        The last speed measurement (rad/s) and encoder reading (rad).
    sensor : tuple
        The sensors' settings (:func:`sensors`).
    T : float
        Control period (s).
    p : float
        Pole pairs.
    w, theta_e : float
        The rotor's speed (rad/s) and electrical angle (rad).
    t : float
        Time (s).
    edges : (float, float, float)
        The last two Hall edges (s; -1 before any) and the direction of the last.

    Returns
    -------
    tuple
        ``((w_meas, theta_m), theta_m)``: the speed as measured -- ideal, the encoder
        difference through a first-order filter, or 60 electrical degrees over the time
        between the last two Hall edges, bounded by the time since the last (it decays
        at standstill) -- and the encoder reading ``theta_m`` (rad).
    """
    w_meas, thq_prev = sens
    q_enc, speed_sensor, tf_w = sensor
    thm = encoder_angle(theta_e / p, q_enc)
    if speed_sensor == 0:
        w_meas = w
    elif speed_sensor == 1:
        w_meas += T / (tf_w + T) * ((thm - thq_prev) / T - w_meas)
    else:
        t_edge, t_edge_prev, edge_dir = edges
        w_meas = 0.0
        if t_edge_prev >= 0.0:
            dt_e = max(t_edge - t_edge_prev, t - t_edge)
            w_meas = edge_dir * (math.pi / 3.0) / p / dt_e
    return (w_meas, thm), thm


# ---- plain-Python references of the laws, for tests and the lecture ------------------------
def pid_reference(r, y, kp, ki, kd, Tf, Ts, umax):
    """The position PID law over arrays in plain Python, for tests and the lecture.

    Parameters
    ----------
    r, y : array_like
        Reference and measurement samples (rad).
    kp, ki, kd : float
        Gains (1/s, 1/s^2, -).
    Tf : float
        Derivative filter time constant (s).
    Ts : float
        Sample time (s).
    umax : float
        Output limit (rad/s).

    Returns
    -------
    numpy.ndarray
        The output u (rad/s) at every sample.
    """
    r = np.asarray(r, float)
    y = np.asarray(y, float)
    u = np.zeros_like(y)
    I = D = 0.0
    for k in range(len(y)):
        e = r[k] - y[k]
        dy = y[k] - (y[k - 1] if k else y[0])
        D = Tf / (Tf + Ts) * D - kd / (Tf + Ts) * dy
        I_try = I + ki * Ts * e
        v = kp * e + I_try + D
        if (v > umax and e > 0) or (v < -umax and e < 0):
            I_try = I
        I = I_try
        u[k] = np.clip(kp * e + I + D, -umax, umax)
    return u


def pi_reference(r, y, kp, ki, Ts, umax):
    """The PI law over arrays in plain Python: r, y samples, gains kp, ki, sample time Ts
    (s), output limit umax; returns u at every sample."""
    return pid_reference(r, y, kp, ki, 0.0, 0.0, Ts, umax)
