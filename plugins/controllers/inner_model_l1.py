"""``inner_model_l1``: the inner-model law with an L1 cost on every change of the command.

Issue 23: the total variation (TV) of the v_z command, sum |v[k+1] - v[k]|, is an L1 measure
of its steps. ``inner_model`` (``plugins.controllers.inner_model``) asks at each outer step
for w* = c + PD, c injecting the fault's estimated displacement D through the model of the
autopilot's inner loop; on the SITL w* reverses by a few cm/s every step with the vehicle's
real 1-4 Hz motion, which both c and the PD follow. This law sends the w that minimises, at
each step,

    (w - w*)^2 / 2 + b |w - w_prev|         [b = ``command_band_m_s``, m/s]

a one-step receding-horizon problem: the quadratic keeps the command at the law's, the L1
term prices a change by its size. Its closed form is a play (backlash) on the whole command,
w = w_prev + soft(w* - w_prev, b): w moves only by what exceeds b, so changes of w* smaller
than b are not sent and a reversal costs 2 b before it moves the command.

What the play holds back is charged to the injection (c = w - PD), so the deficit
D - injected carries it and it goes out later through c's lag (``smooth_s``): nothing of D
is lost, and a held-back PD request is not lost either (the deficit it builds raises w*
until the command moves). That memory is what keeps the play from becoming a dead zone on
the height; the injection's lag can then be short, so large, fast changes of D (the fault's
ramp-downs, 0.1-0.5 s) go out nearly at once and small reversals not at all. While nothing
is injected (the inner-loop model not trusted, or ``gated`` without a fault) there is no
deficit to carry a held-back request, and the play would be a dead zone of b / kp1 on the
height: then the command is the plain PD's, without the play.

Parameters as ``inner_model``'s plus ``command_band_m_s`` = b >= 0 (0: the ``inner_model``
law; ``smooth_band_m_s``, the play on c alone, is refused). The play acts on inner_model's
limited command (c within +-``max_comp_m_s``, the whole within +-``max_vz_m_s``), so a
command rising into the limit stops b short of it, off the guard's clamp in the product
rows. That is a choice measured on the SITL
(``docs/control-smoothness.md``): the play on the unlimited request reached the clamp for
0.14-0.27 s on two of four flights and was no more accurate.
"""

from __future__ import annotations

from typing import Any

from plugins.controllers import CONTROLLERS
from plugins.controllers.inner_model import InnerModelFTC
from plugins.controllers.pd import check_gain


@CONTROLLERS.register("inner_model_l1")
class InnerModelL1(InnerModelFTC):
    """``inner_model`` whose command moves only by what a change is worth beyond its L1 cost
    ``command_band_m_s`` [m/s] (see the module)."""

    def __init__(self, command_band_m_s: float = 0.07, **params: Any) -> None:
        self.command_band_m_s = check_gain("command_band_m_s", command_band_m_s, upper=1.0)
        if params.get("smooth_band_m_s", 0.0):
            raise ValueError("smooth_band_m_s: inner_model_l1 plays the whole command, not c")
        super().__init__(**params)

    def reset(self) -> None:
        super().reset()
        self._w_m_s = 0.0
        """The command last sent [m/s] (the play's position)."""

    def _command(self, want: float, pd: float, injecting: bool) -> tuple[float, float]:
        c_star, w_star = super()._command(want, pd, injecting)
        if not injecting:  # nothing would carry what the play holds back: the plain PD
            self._w_m_s = w_star
            return c_star, w_star
        band = self.command_band_m_s  # on the limited command: a rise stops b short of it
        w = min(max(self._w_m_s, w_star - band), w_star + band)
        self._w_m_s = w
        return w - (w_star - c_star), w
