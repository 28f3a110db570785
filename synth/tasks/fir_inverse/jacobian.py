"""The 5-input to 8-electrode transformation ``J`` of Omidbeike et al. [1]_ eq. (1)-(2).

``v = J u`` maps ``u = [u_x, u_y, u_z, u_theta_x, u_theta_y]`` to the electrode voltages
``v = [v_xt+, v_xb+, v_xt-, v_xb-, v_yt+, v_yb+, v_yt-, v_yb-]``.

The paper prints two versions that disagree in the last two rows:

* eq. (1): row 7 ``[0, -1, 1, -1, 0]``, row 8 ``[0, -1, -1, 1, 1]``;
* eq. (2): ``v_yt- = u_y + u_z - u_theta_x``, ``v_yb- = u_y - u_z + u_theta_x``.

Sec. II says a translation drives the ``+`` electrodes with one sign and the ``-``
electrodes with the opposite sign (the ``u_x`` column ``[1, 1, -1, -1, 0, 0, 0, 0]``), so
the ``u_y`` column is ``[0, 0, 0, 0, 1, 1, -1, -1]`` as eq. (1) has it; the stray ``1``
for ``u_theta_y`` in row 8 of eq. (1) appears nowhere in eq. (2).  :data:`J` takes eq. (1)
without that entry: every input drives its own electrode pattern and the columns are
orthogonal (``J^T J = diag(4, 4, 8, 4, 4)``).  Eq. (1) as printed is not orthogonal (its
row-8 entry couples ``u_theta_y`` with ``u_y``, ``u_z`` and ``u_theta_x``); eq. (2) as
printed is orthogonal but drives all four y electrodes with the same sign of ``u_y``,
against Sec. II.  The 3x3 stand-in of :mod:`.mimo_stage` starts after ``J``, at the
``(u_z, u_theta_x, u_theta_y)`` inputs, as the paper's experiments did (Sec. III).

References
----------
.. [1] M. Omidbeike, A. A. Eielsen, Y. K. Yong, A. J. Fleming, "Multivariable model-less
   feedforward control of a monolithic nanopositioning stage with FIR filter inversion".
"""

from __future__ import annotations

import numpy as np

__all__ = ["J", "J_EQ1_AS_PRINTED", "electrode_voltages", "INPUTS", "ELECTRODES"]

INPUTS = ("u_x", "u_y", "u_z", "u_theta_x", "u_theta_y")
ELECTRODES = ("v_xt+", "v_xb+", "v_xt-", "v_xb-", "v_yt+", "v_yb+", "v_yt-", "v_yb-")

#: Eq. (1) of Omidbeike et al. exactly as printed.
J_EQ1_AS_PRINTED = np.array([
    [1, 0, 1, 0, 1],
    [1, 0, -1, 0, -1],
    [-1, 0, 1, 0, -1],
    [-1, 0, -1, 0, 1],
    [0, 1, 1, 1, 0],
    [0, 1, -1, -1, 0],
    [0, -1, 1, -1, 0],
    [0, -1, -1, 1, 1],
], dtype=float)

#: The consistent reading (module docstring): eq. (1) without row 8's ``u_theta_y`` entry.
J = J_EQ1_AS_PRINTED.copy()
J[7, 4] = 0.0


def electrode_voltages(u) -> np.ndarray:
    """``v = J u`` for ``u`` of shape ``(5,)`` or ``(n, 5)``.

    Parameters
    ----------
    u : array_like, shape (5,) or (n, 5)
        The inputs :data:`INPUTS`.

    Examples
    --------
    >>> electrode_voltages([0, 0, 1, 0, 0]).tolist()   # u_z: all electrodes, alternating
    [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
    """
    u = np.asarray(u, dtype=float)
    if u.shape[-1] != 5:
        raise ValueError(f"u: expected 5 inputs {INPUTS} in the last axis, got shape {u.shape}")
    return u @ J.T
