"""The SOP plans arm what the procedure says, before anything runs."""
import pytest

from protocols.plan_stubs import SegmentOutcome
from protocols.plans import sop


def messages(plan):
    """Every message of a plan, each segment answered as completed (plans receive
    answers: the ramp's outcome decides whether the peak hold follows)."""
    gen, answer, out = iter(plan), None, []
    while True:
        try:
            msg = gen.send(answer)
        except StopIteration:
            return out
        out.append(msg)
        answer = (SegmentOutcome(msg.kwargs["name"], "done", 0.0)
                  if msg.command in ("segment", "jog") else None)


@pytest.mark.parametrize("setup", ["fc", "bsj"])
def test_sop_arms_the_9_mm_vl_hard_stop(setup):
    """SOP step 9: an event monitor on VL travel at +/-9 mm that stops and holds."""
    armed = [m.kwargs["monitors"] for m in messages(sop(setup)) if m.command == "set_monitors"]
    assert len(armed) == 1
    stop = armed[0][0]
    assert (stop.kind, stop.axis, stop.action) == ("pose", "SI", "stop_hold")
    assert (stop.low, stop.high) == pytest.approx((-9e-3, 9e-3), rel=1e-12)
