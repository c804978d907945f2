"""Payload items in built missions: ROI around each target, photos, video, gimbal, altitude frames."""

from __future__ import annotations

import math

import pytest

from mavsurv.errors import InputError
from mavsurv.mission import formats
from mavsurv.mission.builder import MissionOptions, build_mission
from mavsurv.mission.items import MavCmd, MavFrame, deg_to_e7


def _groups(m):
    """For each target waypoint: (the item before, the waypoint, the items after up to the next NAV item)."""
    items = list(m.items)
    out = {}
    for name, seq in m.target_seqs.items():
        k = next(i for i, it in enumerate(items) if it.seq == seq)
        after = []
        for it in items[k + 1:]:
            if it.command in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND, MavCmd.NAV_RETURN_TO_LAUNCH, MavCmd.DO_JUMP):
                break
            after.append(it.command)
        out[name] = (items[k - 1], items[k], after)
    return out


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_roi_is_set_on_each_target_before_its_waypoint_and_cleared_after(paper_route, autopilot):
    smap = paper_route.survey_map
    m = build_mission(paper_route, MissionOptions(autopilot=autopilot))  # camera="roi" is the default
    groups = _groups(m)
    assert set(groups) == {t.name for t in smap.targets}
    for name, (before, wp, after) in groups.items():
        lat, lon = smap.grid.cell_to_latlon(next(t.cell for t in smap.targets if t.name == name))
        assert before.command == MavCmd.DO_SET_ROI_LOCATION
        assert (before.x, before.y, before.z, before.frame) == (deg_to_e7(lat), deg_to_e7(lon), 0.0, wp.frame)
        assert (wp.x, wp.y) == (before.x, before.y)
        assert after == [MavCmd.DO_SET_ROI_NONE]
    n_none = len(build_mission(paper_route, MissionOptions(autopilot=autopilot, camera="none")).items)
    assert len(m.items) == n_none + 2 * len(smap.targets)


def test_photo_is_image_capture_on_px4_and_digicam_on_ardupilot(paper_route):
    px4 = build_mission(paper_route, MissionOptions(autopilot="px4", camera="photo"))
    ap = build_mission(paper_route, MissionOptions(autopilot="ardupilot", camera="photo"))
    for name, (_b, _wp, after) in _groups(px4).items():
        assert after == [MavCmd.IMAGE_START_CAPTURE, MavCmd.DO_SET_ROI_NONE], name
    for name, (_b, _wp, after) in _groups(ap).items():
        assert after == [MavCmd.DO_DIGICAM_CONTROL, MavCmd.DO_SET_ROI_NONE], name
    shots = [it for it in px4.items if it.command == MavCmd.IMAGE_START_CAPTURE]
    # one image each (p3), capture sequence numbers 1, 2, 3 (p4), interval 0 (p2)
    assert [(it.param2, it.param3, it.param4) for it in shots] == [(0.0, 1.0, float(k)) for k in (1, 2, 3)]
    digicam = [it for it in ap.items if it.command == MavCmd.DO_DIGICAM_CONTROL]
    assert [(it.x, it.y, it.frame) for it in digicam] == [(1, k, MavFrame.MISSION) for k in (1, 2, 3)]


def test_video_runs_from_after_takeoff_to_before_the_landing(paper_route):
    m = build_mission(paper_route, MissionOptions(autopilot="px4", camera="video", loop=2))
    cmds = [it.command for it in m.items]
    assert cmds[:3] == [MavCmd.NAV_TAKEOFF, MavCmd.DO_CHANGE_SPEED, MavCmd.VIDEO_START_CAPTURE]
    assert cmds[-3:] == [MavCmd.DO_JUMP, MavCmd.VIDEO_STOP_CAPTURE, MavCmd.NAV_LAND]
    assert cmds.count(MavCmd.DO_SET_ROI_LOCATION) == 3  # video points at the targets too
    jump = m.items[-3]
    assert m.items[int(jump.param1)].command == MavCmd.NAV_WAYPOINT  # the start cell is no target here


@pytest.mark.parametrize(("command", "expected"), [("manager", MavCmd.DO_GIMBAL_MANAGER_PITCHYAW),
                                                   ("mount", MavCmd.DO_MOUNT_CONTROL)])
def test_gimbal_pitch_after_speed_and_after_every_roi_none(paper_route, command, expected):
    m = build_mission(paper_route, MissionOptions(autopilot="ardupilot", gimbal_pitch_deg=-35.0,
                                                  gimbal_command=command))
    cmds = [it.command for it in m.items]
    gimbals = [i for i, c in enumerate(cmds) if c == expected]
    assert cmds[gimbals[0] - 1] == MavCmd.DO_CHANGE_SPEED
    assert all(cmds[i - 1] == MavCmd.DO_SET_ROI_NONE for i in gimbals[1:])
    assert len(gimbals) == 1 + cmds.count(MavCmd.DO_SET_ROI_NONE) == 4
    assert {m.items[i].param1 for i in gimbals} == {-35.0}
    if command == "mount":
        assert {m.items[i].z for i in gimbals} == {2.0}  # MAV_MOUNT_MODE_MAVLINK_TARGETING


def test_altitude_frames(paper_route):
    smap = paper_route.survey_map
    rel = build_mission(paper_route, MissionOptions(autopilot="ardupilot"))
    amsl = build_mission(paper_route, MissionOptions(autopilot="ardupilot", altitude_frame="amsl"))
    terr = build_mission(paper_route, MissionOptions(autopilot="ardupilot", altitude_frame="terrain"))
    ground = smap.grid.alt_m
    for a, b, c in zip(rel.items[1:], amsl.items[1:], terr.items[1:], strict=True):
        if a.frame == MavFrame.GLOBAL_RELATIVE_ALT_INT:
            assert (b.frame, b.z) == (MavFrame.GLOBAL_INT, a.z + ground)
            assert (c.frame, c.z) == (MavFrame.GLOBAL_TERRAIN_ALT_INT, a.z)
        else:
            assert a == b == c
    with pytest.raises(InputError, match="terrain is not supported by PX4"):
        build_mission(paper_route, MissionOptions(autopilot="px4", altitude_frame="terrain"))


@pytest.mark.parametrize("bad", [{"camera": "flash"}, {"gimbal_pitch_deg": -91.0}, {"gimbal_pitch_deg": math.nan},
                                 {"gimbal_command": "servo"}, {"altitude_frame": "agl"}])
def test_bad_payload_options(bad):
    with pytest.raises(ValueError, match="not understood"):
        MissionOptions(**bad)


def test_every_payload_item_round_trips_through_plan_and_waypoints(paper_route):
    for ap in ("px4", "ardupilot"):
        for cam in ("roi", "photo", "video"):
            for frame in ("relative", "amsl") + (("terrain",) if ap == "ardupilot" else ()):
                m = build_mission(paper_route, MissionOptions(autopilot=ap, camera=cam, gimbal_pitch_deg=-20.5,
                                                              altitude_frame=frame))
                for fmt in ("plan", "wpl"):
                    back = formats.loads(formats.dumps(m, fmt), fmt, autopilot=ap)
                    assert back.items == m.items, (ap, cam, frame, fmt)


def test_map_exports_show_payload_actions(paper_route):
    import json

    m = build_mission(paper_route, MissionOptions(autopilot="px4", camera="photo", gimbal_pitch_deg=-30.0))
    doc = json.loads(formats.dumps(m, "geojson"))
    rois = [f for f in doc["features"] if f["properties"]["featureType"] == "roi"]
    actions = [f for f in doc["features"] if f["properties"]["featureType"] == "payload"]
    roi_items = [it for it in m.items if it.command == MavCmd.DO_SET_ROI_LOCATION]
    assert [f["properties"]["seq"] for f in rois] == [it.seq for it in roi_items]
    assert [f["geometry"]["coordinates"][:2] for f in rois] == [[it.lon_deg, it.lat_deg] for it in roi_items]
    others = [it for it in m.items if it.command in (MavCmd.IMAGE_START_CAPTURE, MavCmd.DO_SET_ROI_NONE,
                                                     MavCmd.DO_GIMBAL_MANAGER_PITCHYAW)]
    assert [(f["properties"]["seq"], f["properties"]["command"]) for f in actions] == \
        [(it.seq, it.command) for it in others]
    kml = formats.dumps(m, "kml")
    for it in roi_items + others:
        assert f"<name>{it.seq} {MavCmd(it.command).name}</name>" in kml
