"""The plug-in repetitive-control loop: the structure shared by three of the papers.

One block diagram covers the plug-in RC schemes of Li et al. [1]_, C.-X. Li et al. (2015)
[2]_ and Eielsen et al. [3]_::

            r_c = r + u_rc (reference injection)
    r ──┬──▶ controller K([r_c, y_m]) ──u──▶(+)──u_t──▶(+ d_in)──▶ H ──v──▶ P ──y──▶(+ d_out)─ y_out
        │                                    ▲ u_rc (plant-input injection)                     │
        │         ┌──────── RC path ─────────┘                                                   │
        │   x = E e + M u_t ──▶ L ──▶ u_rc                                                        │
        └──(+)── e = r - y_m  ◀──────────────── y_m = y_out + noise ◀──────────────────────────────┘

* ``P`` -- the plant, a discrete SISO state space with ``D == 0`` (strictly
  proper, so the loop has no algebraic loop).
* ``K`` -- the controller, a discrete state space with two inputs ``[r_c, y_m]`` and one
  output ``u``: ``u = K_r r_c + K_y y_m``.  For unity feedback ``K_r = C``, ``K_y = -C``
  (:func:`~synth.harness.statespace.unity_feedback`); the general form carries the
  reference and feedback filters of [3]_ (:func:`~synth.harness.statespace.two_degree_of_freedom`).
* ``L`` -- the RC path, a series chain of :class:`~synth.harness.stages.Stage` objects;
  ``E`` -- an optional chain in front of it acting on the error (identity by default);
  ``M`` -- an optional chain feeding the total plant input ``u_t`` back into the RC input
  (disconnected by default).  ``M`` is what the MRC of [2]_ needs: its sensitivity ([2]_
  eq. 8, 13) is reproduced exactly by ``E = P_ZPET``, ``M = z^-m``, ``L = Q`` with
  plant-input injection.
* ``inject="reference"``: ``r_c = r + u_rc`` ([1]_, where ``C_i`` inverts the closed loop);
  ``inject="plant_input"``: ``u_t = u + u_rc`` ([2]_, where ``P_ZPET`` inverts the plant).
* ``H`` -- an optional hysteresis operator (:mod:`synth.harness.hysteresis`);
  identity in every frequency-domain method (they describe the linear loop).

Frequencies are ``omega`` in rad/sample (``[0, pi]``).  Long delays are never
polynomials: a stage delay ``D`` is ``exp(-1j*omega*D)`` on a grid and a ring
buffer in time (:mod:`synth.harness.simulate`).

References
----------
.. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
   stages for high-speed scanning using low-pass FIR variable fractional delay filter", IEEE/ASME
   Transactions on Mechatronics.
.. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning stage
   using modified repetitive control", IEEE Trans. Autom. Sci. Eng., 2015.
.. [3] A. A. Eielsen, J. T. Gravdahl, K. K. Leang, "Low-order continuous-time robust repetitive
   control: application in nanopositioning".
"""

from __future__ import annotations

import numpy as np

from .stages import as_chain, chain_response, chain_state_space
from .statespace import StateSpace, append_blocks, as_state_space, series, unity_feedback

__all__ = ["PluginLoop"]


class PluginLoop:
    """A plug-in RC closed loop (see the module docstring for the block diagram).

    Parameters
    ----------
    plant : system
        Discrete SISO plant ``P`` with ``D == 0`` (any form :func:`as_state_space` reads).
    controller : system
        Two-input ``[r_c, y_m] -> u`` state space, or a SISO ``C`` which is read as
        unity feedback (:func:`unity_feedback`).
    rc : Stage or sequence of Stage, optional
        The RC path ``L``.  Empty / None: no RC (``u_rc = 0``).
    inject : {"reference", "plant_input"}, default "reference"
        Where ``u_rc`` enters the loop.
    rc_input : Stage or sequence of Stage, optional
        Chain ``E`` on the error in front of ``L`` (identity when empty).
    rc_feedback : Stage or sequence of Stage, optional
        Chain ``M`` from the total plant input ``u_t`` into the RC input;
        must be strictly causal (its first stage a ``filter`` with ``D >= 1``).
        None: disconnected.
    fs_hz : float, optional
        Sampling rate, for :meth:`omega` and reports.

    Notes
    -----
    With ``K_r, K_y`` the controller's responses to ``r_c`` and ``y``, ``G = K_r``
    for reference injection and ``G = 1`` for plant-input injection, solving the
    loop equations ``e = r - P u_t``, ``u_t = K_r r + K_y P u_t + G L (E e + M u_t)``
    gives the sensitivity ``e/r``

    .. math::  S = \\frac{1 - P (K_r + K_y) - G L M}{1 - P K_y + G L (E P - M)} .

    Special cases: unity feedback (``K_r = C = -K_y``), reference injection,
    ``E = 1``, ``M = 0``: ``S = 1/(1 + P C (1 + L))`` (Li et al. [1]_ Fig. 1); plant-input
    injection, ``E = P_ZPET``, ``M = z^-m``, ``L = Q``:
    ``S = (1 - z^-m Q)/(1 + P C + (P P_ZPET - z^-m) Q)`` (C.-X. Li et al. (2015) [2]_ eq. 8, 13).
    Without RC (``L = 0``): ``S_0 = (1 - P (K_r + K_y))/(1 - P K_y)``.

    References
    ----------
    .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of nanopositioning
       stages for high-speed scanning using low-pass FIR variable fractional delay filter",
       IEEE/ASME Transactions on Mechatronics.
    .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
       stage using modified repetitive control", IEEE Trans. Autom. Sci. Eng., 2015.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.harness import Stage, pi_state_space
    >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
    ...                   rc=[Stage.loop([0.25, 0.5, 0.25], delay=49, gain=1.0),
    ...                       Stage.filter(gain=0.5)], fs_hz=50e3)
    >>> loop.is_stable()
    True
    >>> w = 2 * np.pi * 1000.0 / 50e3 * np.array([1.0, 1.5])  # a harmonic and a midpoint
    >>> bool(abs(loop.sensitivity(w)[0]) < abs(loop.baseline_sensitivity(w)[0]))
    True
    """

    INJECT = ("reference", "plant_input")

    def __init__(self, plant, controller, rc=(), *, inject: str = "reference", rc_input=(),
                 rc_feedback=None, fs_hz: float | None = None):
        p = as_state_space(plant, name="plant")
        if p.shape[1:] != (1, 1):
            raise ValueError(f"plant: expected a SISO system, got {p.shape[1]} inputs and "
                             f"{p.shape[2]} outputs")
        if p.D[0, 0] != 0.0:
            raise ValueError(
                f"plant: expected a strictly proper plant (D == 0), got D = {p.D[0, 0]:g}; "
                "a direct feedthrough would make the loop algebraic"
            )
        k = as_state_space(controller, name="controller")
        if k.shape[1:] == (1, 1):
            k = unity_feedback(k)
        if k.shape[1:] != (2, 1):
            raise ValueError(
                f"controller: expected 2 inputs [r_c, y] and 1 output, got {k.shape[1]} inputs "
                f"and {k.shape[2]} outputs"
            )
        if inject not in self.INJECT:
            raise ValueError(f"inject: expected one of {self.INJECT}, got {inject!r}")
        self.plant = p
        self.controller = k
        self.rc = as_chain(rc, "rc")
        self.rc_input = as_chain(rc_input, "rc_input")
        self.rc_feedback = None if rc_feedback is None else as_chain(rc_feedback, "rc_feedback")
        if self.rc_feedback is not None:
            if len(self.rc_feedback) == 0:
                raise ValueError("rc_feedback: expected at least one Stage (None disconnects it); "
                                 "an empty chain is an algebraic loop")
            first = self.rc_feedback[0]
            if first.kind != "filter" or first.delay < 1:
                raise ValueError(
                    f"rc_feedback[0]: expected a 'filter' stage with delay D >= 1 (strictly "
                    f"causal feedback of u_t), got kind={first.kind!r}, D={first.delay}"
                )
        if fs_hz is not None and not (np.isfinite(fs_hz) and fs_hz > 0):
            raise ValueError(f"fs_hz: expected a positive sampling rate, got {fs_hz}")
        self.inject = inject
        self.fs_hz = None if fs_hz is None else float(fs_hz)

    # ---------------------------------------------------------------------------------------
    def __repr__(self) -> str:
        return (f"PluginLoop(plant {self.plant.shape[0]} states, controller "
                f"{self.controller.shape[0]} states, rc={len(self.rc)} stages, "
                f"inject={self.inject!r})")

    @property
    def has_rc(self) -> bool:
        return len(self.rc) > 0

    def without_rc(self) -> PluginLoop:
        """The baseline loop (same plant and controller, no RC path)."""
        return PluginLoop(self.plant, self.controller, fs_hz=self.fs_hz)

    def with_rc(self, rc, *, inject: str = "reference", rc_input=(), rc_feedback=None
                ) -> PluginLoop:
        """This loop's plant and controller with the RC path ``rc`` plugged in.

        Every RC scheme of a task is built from the one baseline loop of
        :func:`synth.tasks.contract.baseline_loop` this way; the arguments are those of
        :class:`PluginLoop`.

        Examples
        --------
        >>> from synth.harness import Stage, pi_state_space
        >>> base = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3),
        ...                   fs_hz=50e3)
        >>> base.with_rc([Stage.loop(delay=50)]).has_rc, base.has_rc
        (True, False)
        """
        return PluginLoop(self.plant, self.controller, rc, inject=inject, rc_input=rc_input,
                          rc_feedback=rc_feedback, fs_hz=self.fs_hz)

    def omega(self, f_hz) -> np.ndarray:
        """``2 pi f / fs`` in rad/sample (needs ``fs_hz``)."""
        if self.fs_hz is None:
            raise ValueError("fs_hz: this loop was built without fs_hz; pass fs_hz=... to use Hz")
        return 2.0 * np.pi * np.asarray(f_hz, dtype=float) / self.fs_hz

    # frequency responses -------------------------------------------------------------------
    def plant_response(self, omega) -> np.ndarray:
        """``P(e^{j omega})``."""
        return self.plant.frequency_response(omega)[:, 0, 0]

    def controller_response(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """``(K_r, K_y)`` on the grid."""
        h = self.controller.frequency_response(omega)
        return h[:, 0, 0], h[:, 0, 1]

    def rc_response(self, omega) -> np.ndarray:
        """``L(e^{j omega})``, the product of the RC stages (0 when there is no RC)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if not self.has_rc:
            return np.zeros(omega.shape, dtype=complex)
        return chain_response(self.rc, omega)

    def baseline_responses(self, omega, *, modal: bool = False) -> dict[str, np.ndarray]:
        """Responses of the stable baseline loop (no RC) from ``[r_c, d_u]`` to ``[y, u_t]``.

        ``d_u`` is a signal added at the plant input.  Keys: ``"T0"`` (``y/r_c``),
        ``"U0"`` (``u_t/r_c``), ``"Pd"`` (``y/d_u``), ``"Su"`` (``u_t/d_u``) and
        ``"S0" = 1 - T0``.  Computed from the closed-loop state space, so an
        integrator in the controller gives no singularity at ``omega = 0``.

        ``modal=True`` evaluates the state space in its eigenbasis (computed once per loop):
        ``C V (zI - Lambda)^-1 V^-1 B + D``, O(n) per frequency instead of a solve, for
        grids of 10^5 points and more (an exact steady state's DFT bins).  It agrees with the
        solve to ``~cond(V) eps`` in absolute terms, and falls back to the solve when the
        eigenvectors are ill-conditioned (``cond(V) > 1e8``).

        Examples
        --------
        >>> from synth.harness import pi_state_space
        >>> loop = PluginLoop(([0.5], [1.0, -0.5]), pi_state_space(0.1, 6000.0, 50e3))
        >>> w = np.linspace(0, np.pi, 7)
        >>> a, b = loop.baseline_responses(w), loop.baseline_responses(w, modal=True)
        >>> bool(max(np.max(abs(a[k] - b[k])) for k in a) < 1e-12)
        True
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        modes = self._modes() if modal else None
        if modes is None:
            h = self.baseline_state_space().frequency_response(omega)
        else:
            lam, cl, br, d = modes
            z = np.exp(1j * omega)
            h = np.empty((omega.size, *d.shape), dtype=complex)
            h[:] = d
            for i in range(lam.size):  # n elementwise passes: no BLAS threads for 4 columns
                ri = 1.0 / (z - lam[i])
                for (a, b), res in np.ndenumerate(np.outer(cl[i], br[i])):
                    h[:, a, b] += res * ri
        t0 = h[:, 0, 0]
        return {"T0": t0, "U0": h[:, 1, 0], "Pd": h[:, 0, 1], "Su": h[:, 1, 1], "S0": 1.0 - t0}

    def _modes(self):
        """``(lambda, (C V)^T, V^-1 B, D)`` of the baseline state space, or None (defective)."""
        if not hasattr(self, "_modes_cache"):
            ss = self.baseline_state_space()
            out = None
            if ss.A.size:
                lam, v = np.linalg.eig(ss.A)
                if np.linalg.cond(v) < 1e8:
                    out = (lam, (ss.C @ v).T, np.linalg.solve(v, ss.B), ss.D)
            self._modes_cache = out
        return self._modes_cache

    def _rc_inverse(self, omega) -> np.ndarray:
        """``1/L`` stage by stage (a loop stage inverts without a division)."""
        inv = np.ones(omega.shape, dtype=complex)
        with np.errstate(invalid="ignore"):
            for st in self.rc:
                inv = inv * st.inverse_response(omega)
        return inv

    def sensitivity(self, omega, *, baseline: dict | None = None) -> np.ndarray:
        """``S = e/r`` including the RC path (see the class Notes).

        Evaluated as ``S = S0 - Y_w (E S0 + M U0) / (1/L + E Y_w - M U_w)`` with
        the stable baseline responses (:meth:`baseline_responses`), ``(Y_w, U_w) =
        (T0, U0)`` for reference injection and ``(Pd, Su)`` for plant-input
        injection: algebraically the formula of the Notes, but finite where the
        controller or the internal model has a pole on the unit circle.

        ``baseline``: :meth:`baseline_responses` on the same ``omega``, computed once for
        several RC schemes of the same baseline loop (they do not depend on the RC path).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        b = self.baseline_responses(omega) if baseline is None else baseline
        if b["S0"].shape != omega.shape:
            raise ValueError(f"baseline: expected responses on the {omega.size} points of "
                             f"omega, got {b['S0'].shape}")
        if not self.has_rc:
            return b["S0"]
        yw, uw = (b["T0"], b["U0"]) if self.inject == "reference" else (b["Pd"], b["Su"])
        e = chain_response(self.rc_input, omega)
        m = (np.zeros(omega.shape, dtype=complex) if self.rc_feedback is None
             else chain_response(self.rc_feedback, omega))
        inv_l = self._rc_inverse(omega)
        with np.errstate(divide="ignore", invalid="ignore"):
            corr = yw * (e * b["S0"] + m * b["U0"]) / (inv_l + e * yw - m * uw)
        corr = np.where(np.isfinite(inv_l), corr, 0.0)  # L = 0 there: no RC action
        return b["S0"] - corr

    def baseline_sensitivity(self, omega) -> np.ndarray:
        """``S_0 = (1 - P (K_r + K_y)) / (1 - P K_y)``: the loop without RC."""
        return self.baseline_responses(omega)["S0"]

    def complementary(self, omega) -> np.ndarray:
        """``T = y/r = 1 - S`` including RC (C.-X. Li et al. (2015) [1]_ eq. 13).

        References
        ----------
        .. [1] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
           stage using modified repetitive control", IEEE Trans. Autom. Sci. Eng., 2015.
        """
        return 1.0 - self.sensitivity(omega)

    def baseline_complementary(self, omega) -> np.ndarray:
        """``T_0 = y/r = 1 - S_0``; for unity feedback ``P C / (1 + P C)``."""
        return self.baseline_responses(omega)["T0"]

    # stability -----------------------------------------------------------------------------
    def baseline_state_space(self) -> StateSpace:
        """Closed loop without RC: inputs ``[r_c, d_u]``, outputs ``[y, u_t]``.

        ``d_u`` is added at the plant input (``u_t = u + d_u``); states ``[x_P, x_K]``.
        """
        p, k = self.plant, self.controller
        ap, bp, cp = p.A, p.B, p.C
        ac, bc, cc, dc = k.A, k.B, k.C, k.D
        nc = ac.shape[0]
        bcr, bcy = bc[:, :1], bc[:, 1:]
        dr, dy = dc[0, 0], dc[0, 1]
        a = np.block([[ap + bp * dy @ cp, bp @ cc], [bcy @ cp, ac]])
        b = np.block([[bp * dr, bp], [bcr, np.zeros((nc, 1))]])
        c = np.block([[cp, np.zeros((1, nc))], [dy * cp, cc]])
        d = np.array([[0.0, 0.0], [dr, 1.0]])
        return StateSpace(a, b, c, d)

    def baseline_poles(self) -> np.ndarray:
        """Closed-loop poles of the loop without RC."""
        return self.baseline_state_space().poles()

    def poles(self) -> np.ndarray:
        """Closed-loop poles including the RC path, at the stages' final gains.

        The state dimension grows with the delays (a shift register per sample
        of delay): fine for ``N`` up to a few thousand.
        """
        if not self.has_rc:
            return self.baseline_poles()
        return self.state_space().poles()

    def state_space(self) -> StateSpace:
        """The full linear closed loop at the stages' final gains (hysteresis = identity).

        Inputs ``[r, d_in, noise]``, outputs ``[e, u_t]`` (``e = r - y``, the true
        error); states ``[x_P, x_K, x_RC]``.  Its ``e/r`` response equals
        :meth:`sensitivity`.
        """
        p, k = self.plant, self.controller
        lss = chain_state_space(self.rc) if self.has_rc else StateSpace(
            np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.0]])
        ess = chain_state_space(self.rc_input)
        mss = (None if self.rc_feedback is None else chain_state_space(self.rc_feedback))
        if mss is None:
            mss = StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.0]])
        em = append_blocks(ess, mss)  # [e_m, u_t] -> [E e_m, M u_t]
        em = StateSpace(em.A, em.B, em.C.sum(axis=0, keepdims=True),
                        em.D.sum(axis=0, keepdims=True))
        rcb = series(em, lss)  # RC block: [e_m, u_t] -> u_rc
        if rcb.D[0, 1] != 0.0:
            raise ValueError("rc_feedback: the RC path has a direct feedthrough from u_t")
        rho = 1.0 if self.inject == "reference" else 0.0
        np_, nk, nr = p.A.shape[0], k.A.shape[0], rcb.A.shape[0]
        n = np_ + nk + nr
        ix_p, ix_k, ix_r = slice(0, np_), slice(np_, np_ + nk), slice(np_ + nk, n)

        # every signal is (coefficients on the states, coefficients on [r, d_in, noise])
        def sig():
            return np.zeros(n), np.zeros(3)

        y_x, y_i = sig()
        y_x[ix_p] = p.C[0]
        ym_x, ym_i = y_x.copy(), y_i + np.array([0.0, 0.0, 1.0])
        em_x, em_i = -ym_x, np.array([1.0, 0.0, 0.0]) - ym_i
        e_x, e_i = -y_x, np.array([1.0, 0.0, 0.0])
        urc_x, urc_i = rcb.D[0, 0] * em_x, rcb.D[0, 0] * em_i
        urc_x[ix_r] += rcb.C[0]
        rc_x, rc_i = rho * urc_x, np.array([1.0, 0.0, 0.0]) + rho * urc_i
        dr, dy = k.D[0, 0], k.D[0, 1]
        u_x, u_i = dr * rc_x + dy * ym_x, dr * rc_i + dy * ym_i
        u_x[ix_k] += k.C[0]
        ut_x, ut_i = u_x + (1 - rho) * urc_x, u_i + (1 - rho) * urc_i
        v_x, v_i = ut_x, ut_i + np.array([0.0, 1.0, 0.0])
        a = np.zeros((n, n))
        b = np.zeros((n, 3))
        a[ix_p, ix_p] += p.A
        a[ix_p] += np.outer(p.B[:, 0], v_x)
        b[ix_p] += np.outer(p.B[:, 0], v_i)
        a[ix_k, ix_k] += k.A
        a[ix_k] += np.outer(k.B[:, 0], rc_x) + np.outer(k.B[:, 1], ym_x)
        b[ix_k] += np.outer(k.B[:, 0], rc_i) + np.outer(k.B[:, 1], ym_i)
        a[ix_r, ix_r] += rcb.A
        a[ix_r] += np.outer(rcb.B[:, 0], em_x) + np.outer(rcb.B[:, 1], ut_x)
        b[ix_r] += np.outer(rcb.B[:, 0], em_i) + np.outer(rcb.B[:, 1], ut_i)
        return StateSpace(a, b, np.vstack([e_x, ut_x]), np.vstack([e_i, ut_i]))

    def is_stable(self, *, include_rc: bool = False, tol: float = 1e-9) -> bool:
        """All closed-loop poles strictly inside the unit circle (``|z| < 1 - tol``).

        ``include_rc=False`` checks the baseline loop (the assumption of Theorem 1 of
        Li et al. [1]_ and C.-X. Li et al. (2015) [2]_); ``include_rc=True`` the full loop at
        final gains (:meth:`state_space`).

        Notes
        -----
        With ``include_rc=True`` a pole on or outside the circle is ignored when it is a
        *hidden* mode (PBH test: uncontrollable from ``[r, d_in, noise]`` or unobservable in
        ``[e, u_t]``).  Typical case: the controller's integrator and an internal model with
        unit DC gain both integrate the same error at plant-input injection, so one
        combination of the two sits at ``z = 1`` for ever without being excited or seen.

        References
        ----------
        .. [1] L. Li, Z. Chen, S. S. Aphale, L. Zhu, "Fractional repetitive control of
           nanopositioning stages for high-speed scanning using low-pass FIR variable fractional
           delay filter", IEEE/ASME Transactions on Mechatronics.
        .. [2] C.-X. Li, G.-Y. Gu, M.-J. Yang, L.-M. Zhu, "High-speed tracking of a nanopositioning
           stage using modified repetitive control", IEEE Trans. Autom. Sci. Eng., 2015.
        """
        if not include_rc or not self.has_rc:
            poles = self.baseline_poles()
            return bool(poles.size == 0 or np.max(np.abs(poles)) < 1.0 - tol)
        return not self.unstable_modes(tol=tol).size

    def unstable_modes(self, *, tol: float = 1e-9) -> np.ndarray:
        """Poles of the full loop with ``|z| >= 1 - tol`` that are not hidden modes."""
        ss = self.state_space()
        poles = ss.poles()
        bad = []
        n = ss.A.shape[0]
        scale = max(1.0, np.linalg.norm(ss.A, 2))
        for lam in poles[np.abs(poles) >= 1.0 - tol]:
            ai = ss.A - lam * np.eye(n)
            s_c = np.linalg.svd(np.hstack([ai, ss.B]), compute_uv=False)[-1]
            s_o = np.linalg.svd(np.vstack([ai, ss.C]), compute_uv=False)[-1]
            if min(s_c, s_o) > 1e-8 * scale:
                bad.append(lam)
        return np.array(bad, dtype=complex)

    stable = is_stable
