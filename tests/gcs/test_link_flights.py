"""GIVEN a real sitl + fc pair with no mission WHEN gcs.link flies it (arming in HOLD needs
no mission, as on PX4, so the arm is accepted and the MISSION_START refused) THEN the link
disarms before it reports the refusal, so the next reset is accepted at once instead of
after the FC's auto-disarm."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mav

from gcs.link import LinkError
from tests.pairs import pair


def test_a_refused_mission_start_leaves_the_vehicle_disarmed(tmp_path, instance):
    with pair(instance, tmp_path) as (link, sim, fc):
        link.reset_vehicle()
        with pytest.raises(LinkError, match="mission start refused"):
            link.fly_mission(timeout_s=10)
        hb = link.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 2.5)
        assert hb is not None and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
        assert link.command(mav.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1, timeout_s=5) == mav.MAV_RESULT_ACCEPTED
