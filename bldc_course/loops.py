"""Discrete-time building blocks of the sampled loops, with python-control.

The kernel samples the controllers at ``Ts = 1/f_pwm`` and applies a computed voltage
one sample later (one-sample computation delay, as on an MCU).  Everything here is
therefore analysed in discrete time: the continuous linearised plant is sampled with
a zero-order hold (``control.sample_system(..., 'zoh')``, exact for piecewise-constant
averaged voltages), a ``z^-1`` models the computation delay, and the PI is
:func:`discrete_pi`.  ZOH (``Ts/2`` on average) plus the computation delay cost an
equivalent dead time of ``1.5 Ts``, a phase lag of ``360 f 1.5 Ts`` degrees at ``f`` (Hz).
No continuous and discrete ``nlsys`` are ever interconnected (python-control refuses
that); the discrete loops are linear ``StateSpace``/``TransferFunction`` objects.

In FOC the speed PI's output (the q-current reference) feeds the current PIs in the
same interrupt, so the speed loop sees the one-sample delay once, inside the closed
current loop; in six-step the speed PI drives the duty and sees it directly.
"""

from __future__ import annotations

import math
import warnings

import control as ct
import numpy as np
import scipy.optimize
import scipy.signal

from .checks import check_real, check_samples

__all__ = [
    "discrete_pi",
    "delay",
    "ss2tf",
    "tf2ss",
    "zoh_sampled",
    "discrete_loop",
    "closed_loop_bandwidth",
    "freqresp",
    "loop_margins",
    "max_abs_pole",
]

PI_METHODS = ("backward", "forward", "tustin")


# ======================================================================================
# Discrete-time building blocks
# ======================================================================================
def discrete_pi(kp: float, ki: float, Ts: float, method: str = "backward", name=None):
    """A sampled PI controller as a discrete transfer function.

    The law (error ``e`` in, ``u`` out, integrator state ``x``)::

        backward:  x[k] = x[k-1] + ki Ts e[k],   u[k] = kp e[k] + x[k]
                   C(z) = kp + ki Ts z/(z - 1)
        forward:   x[k] = x[k-1] + ki Ts e[k-1]  C(z) = kp + ki Ts/(z - 1)
        tustin:    trapezoidal integral          C(z) = kp + ki Ts/2 (z + 1)/(z - 1)

    ``backward`` is the default: it is what a clamping anti-windup PI computes per
    sample (the new error enters the integral before the output is formed).  The kernel
    should use the same form for the margins here to hold.

    Parameters
    ----------
    kp : float
        Proportional gain (output unit per error unit).
    ki : float
        Integral gain (output unit per error unit per second).
    Ts : float
        Sample time (s), > 0.
    method : str
        ``"backward"``, ``"forward"`` or ``"tustin"``.
    name : str, optional
        System name.

    Returns
    -------
    control.TransferFunction
        Discrete (``dt = Ts``), input ``e``, output ``u``.
    """
    check_real("Ts", Ts, 0.0, unit="s")
    kp, ki = float(kp), float(ki)
    if method == "backward":
        num = [kp + ki * Ts, -kp]
    elif method == "forward":
        num = [kp, ki * Ts - kp]
    elif method == "tustin":
        num = [kp + ki * Ts / 2, ki * Ts / 2 - kp]
    else:
        raise ValueError(f"method = {method!r}: allowed are {', '.join(PI_METHODS)}")
    kw = {} if name is None else {"name": name}
    if ki == 0.0:  # no integrator: a pole-zero pair at z = 1 would stay in state space
        return ct.tf([kp], [1.0], Ts, inputs="e", outputs="u", **kw)
    return ct.tf(num, [1.0, -1.0], Ts, inputs="e", outputs="u", **kw)


def delay(Ts: float, samples: int = 1, inp: str = "u", out: str = "y"):
    """A delay of whole samples, ``z^-samples``, as a discrete state-space system.

    Parameters
    ----------
    Ts : float
        Sample time (s), > 0.
    samples : int
        Number of samples of delay (-), >= 0.
    inp : str
        Input name.
    out : str
        Output name.

    Returns
    -------
    control.StateSpace
        Discrete, ``samples`` states (a shift register), unit gain.
    """
    check_real("Ts", Ts, 0.0, unit="s")
    n = check_samples(samples)
    if n == 0:
        return ct.ss([], [], [], [[1.0]], Ts, inputs=inp, outputs=out)
    A = np.eye(n, k=-1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, n))
    C[0, -1] = 1.0
    return ct.ss(A, B, C, [[0.0]], Ts, inputs=inp, outputs=out)


#: Frequency grids stop this close below Nyquist (python-control warns above it).
NYQ = 1.0 - 1e-9


def ss2tf(sys):
    """``control.ss2tf`` without scipy's round-off warnings, round-off leading terms dropped.

    A discrete numerator's leading coefficient below ``1e-12`` of its largest is the
    round-off of a term that is exactly zero (a delay removes the direct feedthrough)
    and is removed.

    Parameters
    ----------
    sys : control.StateSpace
        SISO state-space model, continuous or discrete.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        G = ct.ss2tf(sys)
    num = np.atleast_1d(np.asarray(G.num[0][0], float))
    den = np.atleast_1d(np.asarray(G.den[0][0], float))
    if G.isdtime(strict=True):
        while num.size > 1 and abs(num[0]) < 1e-12 * np.max(np.abs(num)):
            num = num[1:]
    return ct.tf(num, den, G.dt, inputs=sys.input_labels, outputs=sys.output_labels)


def tf2ss(G):
    """``control.tf2ss`` without scipy's round-off warnings.

    Parameters
    ----------
    G : control.TransferFunction
        The transfer function to realise.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        return ct.tf2ss(G)


def zoh_sampled(plant, Ts):
    """ZOH-sample a continuous LTI plant, or check a discrete one's sample time.

    Parameters
    ----------
    plant : control.LTI
        Continuous plant (sampled) or discrete plant (returned if its ``dt`` is ``Ts``).
    Ts : float
        Sample time (s).
    """
    if plant.isdtime(strict=True):
        if not math.isclose(plant.dt, Ts, rel_tol=1e-12):
            raise ValueError(f"plant.dt = {plant.dt!r} s: must equal Ts = {Ts!r} s")
        return plant
    return ct.sample_system(plant, Ts, "zoh")


def discrete_loop(
    plant,
    kp: float,
    ki: float,
    Ts: float,
    delay_samples: int = 1,
    pi_method: str = "backward",
):
    """Loop transfer function of a sampled PI, the computation delay and a ZOH plant.

    ``L(z) = C(z) z^-delay_samples G_zoh(z)`` with ``G_zoh = control.sample_system(G, Ts,
    'zoh')``: the controller reads the error at sample k and its output is applied from
    sample k + 1 on, held constant over the period.

    Parameters
    ----------
    plant : control.LTI
        SISO plant, continuous (sampled here) or already discrete with ``dt = Ts``.
    kp : float
        Proportional gain (plant-input unit per error unit).
    ki : float
        Integral gain (plant-input unit per error unit per second).
    Ts : float
        Sample time (s).
    delay_samples : int
        Computation delay (samples), default 1; 0 ignores it.
    pi_method : str
        PI discretisation, see :func:`discrete_pi`.

    Returns
    -------
    control.TransferFunction
        ``L(z)`` (-), discrete with ``dt = Ts``.
    """
    n = check_samples(delay_samples)
    Gd = zoh_sampled(plant, Ts)
    if not isinstance(Gd, ct.TransferFunction):
        Gd = ss2tf(Gd)
    C = discrete_pi(kp, ki, Ts, pi_method)
    L = C * ct.tf([1.0], [1.0] + [0.0] * n, Ts) * Gd
    return ct.tf(L.num[0][0], L.den[0][0], Ts, name="L")


def closed_loop_bandwidth(T, dbdrop: float = -3.0) -> float:
    """First frequency (Hz) where ``|T|`` falls ``dbdrop`` dB below its DC gain.

    Continuous systems go to ``control.bandwidth``.  For discrete systems
    ``control.bandwidth`` of python-control 0.10.2 evaluates ``T(j w)`` instead of
    ``T(exp(j w Ts))`` in its root search (fixed upstream in python-control PR #1212),
    so the bracket and the root are found here on the unit circle, up to Nyquist.

    Parameters
    ----------
    T : control.LTI
        SISO system, typically a closed loop.
    dbdrop : float
        Drop (dB), negative; default -3.

    Returns
    -------
    float
        Bandwidth (Hz); ``inf`` if the gain never drops that far below Nyquist, ``nan``
        for an infinite DC gain.
    """
    if not (np.isscalar(dbdrop) and dbdrop < 0):
        raise ValueError(f"dbdrop = {dbdrop!r}: allowed is a negative number (dB)")
    if not T.isdtime(strict=True):
        return float(ct.bandwidth(T, dbdrop)) / (2.0 * math.pi)
    Ts = T.dt
    dc = abs(complex(np.squeeze(T.dcgain())))
    if not math.isfinite(dc):
        return math.nan
    level = dc * 10.0 ** (dbdrop / 20.0)
    w_ny = NYQ * math.pi / Ts
    w = np.logspace(math.log10(w_ny) - 7, math.log10(w_ny), 3000)
    mag = np.abs(freqresp(T, w))
    below = np.nonzero(mag < level)[0]
    if below.size == 0:
        return math.inf
    k = below[0]
    if k == 0:
        return 0.0
    root = scipy.optimize.brentq(
        lambda x: abs(freqresp(T, np.array([x]))[0]) - level, w[k - 1], w[k], xtol=1e-9
    )
    return root / (2.0 * math.pi)


def freqresp(sys, w):
    """Complex frequency response of a SISO system, as a 1-D array.

    Parameters
    ----------
    sys : control.LTI
        SISO system.
    w : array_like
        Angular frequencies (rad/s).
    """
    resp = sys.frequency_response(np.atleast_1d(w))
    return np.atleast_1d(np.squeeze(resp.complex))


def loop_margins(L) -> dict:
    """Stability margins of a loop transfer function, named and with units.

    Wraps ``control.stability_margins`` (gm, pm, sm, wpc, wgc, wms) for the loop broken
    at the measurement, negative feedback assumed.

    Parameters
    ----------
    L : control.LTI
        SISO loop transfer function, continuous or discrete.

    Returns
    -------
    dict
        ``gain_margin`` (-, ratio; ``inf`` if the phase never crosses -180 deg),
        ``gain_margin_db`` (dB), ``phase_margin_deg`` (deg), ``stability_margin``
        (-, the least distance of the Nyquist curve to -1), ``max_sensitivity``
        (-, ``1/stability_margin``), ``phase_crossover_hz``, ``gain_crossover_hz``,
        ``stability_margin_hz`` (Hz; ``nan`` where undefined).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, sm, wpc, wgc, wms = ct.stability_margins(L)

    def hz(w):
        w = float(w)
        return w / (2.0 * math.pi) if math.isfinite(w) else math.nan

    gm = float(gm)
    sm = float(sm)
    return {
        "gain_margin": gm,
        "gain_margin_db": 20.0 * math.log10(gm) if gm > 0 and math.isfinite(gm) else math.inf,
        "phase_margin_deg": float(pm),
        "stability_margin": sm,
        "max_sensitivity": 1.0 / sm if sm > 0 else math.inf,
        "phase_crossover_hz": hz(wpc),
        "gain_crossover_hz": hz(wgc),
        "stability_margin_hz": hz(wms),
    }


def max_abs_pole(sys) -> float:
    """Largest pole magnitude (-) of a discrete system; below 1 it is stable.

    Parameters
    ----------
    sys : control.LTI
        Discrete system.
    """
    p = ct.poles(sys)
    return float(np.max(np.abs(p))) if p.size else 0.0
