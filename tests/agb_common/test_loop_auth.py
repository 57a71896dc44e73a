"""loop_auth: MACs of the loop's messages (README "Start-up, pairing and threat model").

The pure part is checked without ROS; the CDR-tail reader of the recorder is
checked against rclpy's own serialisation for every hot type and several
frame_id lengths (the padding before the fixed fields moves with them)."""
from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from agb_common.loop_auth import (
    HOT,
    KeyError_,
    LoopAuth,
    ReplayGuard,
    new_key,
    order_from_cdr,
    order_of,
    payload,
    payload_from_cdr,
    read_key,
    write_key,
)


def test_key_file_is_created_0600_and_read_back(tmp_path):
    k = write_key(tmp_path / "k")
    assert stat.S_IMODE((tmp_path / "k").stat().st_mode) == 0o600
    assert read_key(tmp_path / "k") == k and len(k) == 32
    with pytest.raises(FileExistsError):
        write_key(tmp_path / "k")                    # never overwrites a key


def test_key_file_readable_by_others_is_refused_in_one_line(tmp_path):
    p = tmp_path / "k"
    write_key(p)
    os.chmod(p, 0o644)
    with pytest.raises(KeyError_, match=r"accessible by group or others \(mode 0644\): chmod 600"):
        read_key(p)


@pytest.mark.parametrize("text", ["zz", "00" * 8, "00" * 65])
def test_bad_key_text_is_refused(tmp_path, text):
    p = tmp_path / "k"
    p.write_text(text)
    os.chmod(p, 0o600)
    with pytest.raises(KeyError_, match="loop key"):
        read_key(p)


def test_missing_key_file_is_one_line(tmp_path):
    with pytest.raises(KeyError_, match="loop key file .*nope"):
        read_key(tmp_path / "nope")


def test_replay_guard_orders_per_topic_and_sender():
    g = ReplayGuard()
    assert g.fresh("/a", 1, 9, 10, 111)
    assert not g.fresh("/a", 1, 9, 10, 111)          # the same message again: a replay
    assert g.fresh("/a", 1, 9, 10, 112)              # same stamp, other content (a status change)
    assert not g.fresh("/a", 1, 9, 9, 113)           # back in time
    assert g.fresh("/a", 2, 9, 5, 114)               # another sender has its own order
    assert g.fresh("/b", 1, 9, 5, 115)               # another topic too
    assert g.fresh("/a", 1, 8, 0, 116)               # a new session starts again


# -- with the message types ------------------------------------------------------------
msgs = pytest.importorskip("agb_msgs.msg")


def _hot_samples(rng, frame_id):
    M = msgs
    tag = M.LoopTag(sender=int(rng.integers(1, 2**63)), session=int(rng.integers(1, 2**63)))
    out = [
        M.DiscDisplacement(step=7, x=rng.normal(), y=rng.normal(), tag=tag),
        M.RotorSpeed(step=2**40 + 3, omega=rng.normal(), angle=rng.normal(), tag=tag),
        M.ValveCommand(step=11, ux=rng.normal(), uy=-rng.normal(), tag=tag),
        M.ImpactForce(step=5, fx=rng.normal(), fy=rng.normal(), tag=tag),
        M.ValveState(step=3, position=rng.normal(size=4), gap=rng.normal(size=4), voltage=rng.normal(size=4),
                     command=rng.normal(size=4), effective_voltage=rng.normal(size=4),
                     pd_filter_state=rng.normal(size=4), saturated=[True, False, True, False],
                     rejected_commands=4, stale_commands=2**32 - 1, foreign_messages=9, tag=tag),
        M.BearingState(step=13, ex=1.0, ey=-2.0, fx=3.0, fy=4.0, eccentricity_ratio=0.5, touchdown=True,
                       contact=False, contact_force=6.0, friction_force=-7.0, contact_force_peak=8.0,
                       contact_events=2**50, tag=tag),
    ]
    for m in out:
        m.header.stamp.sec, m.header.stamp.nanosec = 12, 345_678_901
        m.header.frame_id = frame_id
    return out


@pytest.mark.parametrize("frame_id", ["", "d", "disc", "gas_bearing", "x" * 13])
def test_cdr_tail_reader_matches_rclpy_serialisation_for_every_hot_type(frame_id):
    """The recorder's fast path reads the same canonical payload from the bytes
    as the nodes compute from the message object, for every hot type."""
    from rclpy.serialization import serialize_message
    auth = LoopAuth(new_key())
    samples = _hot_samples(np.random.default_rng(len(frame_id)), frame_id)
    assert {type(m).__name__ for m in samples} == set(HOT)
    for m in samples:
        auth.sign("/agb/t", m)
        raw = serialize_message(m)
        assert payload_from_cdr(type(m).__name__, raw) == payload(m), type(m).__name__
        assert auth.verify_cdr("/agb/t", type(m).__name__, raw) is True
        assert raw[-8:] == m.tag.mac.to_bytes(8, "little")
        assert order_from_cdr(type(m).__name__, raw) == order_of(m) == m.step


def test_forged_altered_or_moved_messages_fail():
    auth = LoopAuth(new_key())
    m = msgs.ValveCommand(step=4, ux=1.0, uy=2.0, tag=msgs.LoopTag(sender=5, session=6))
    auth.sign("/agb/valve_command", m)
    assert auth.verify("/agb/valve_command", m)
    assert not auth.verify("/rig/valve_command", m)          # valid on its own topic only
    for change in (lambda c: setattr(c, "ux", 1.0 + 1e-15), lambda c: setattr(c, "step", 5),
                   lambda c: setattr(c.tag, "sender", 7), lambda c: setattr(c.tag, "session", 7),
                   lambda c: setattr(c.header.stamp, "nanosec", 1)):
        c = msgs.ValveCommand(step=m.step, ux=m.ux, uy=m.uy, tag=msgs.LoopTag(sender=5, session=6, mac=m.tag.mac))
        change(c)
        assert not auth.verify("/agb/valve_command", c)
    other = LoopAuth(new_key())                                # another run's key
    assert not other.verify("/agb/valve_command", m)
    m.tag.mac = 0
    assert not auth.verify("/agb/valve_command", m)           # unsigned


def test_generic_payload_covers_every_field_of_statuses_and_requests():
    from agb_msgs.srv import SetControllerMode, TriggerImpact
    auth = LoopAuth(new_key())
    st = msgs.PlantStatus(step=3, state="running", effective_voltage=np.full(4, 5.0), foreign_messages=2,
                          tag=msgs.LoopTag(sender=1, session=2))
    auth.sign("/agb/plant_status", st)
    assert auth.verify("/agb/plant_status", st)
    st.state = "degraded"
    assert not auth.verify("/agb/plant_status", st)
    st.state, st.effective_voltage[2] = "running", 5.5
    assert not auth.verify("/agb/plant_status", st)
    r = SetControllerMode.Request(mode="off", tag=msgs.LoopTag(sender=1, session=2))
    auth.sign("/agb/set_mode", r)
    assert auth.verify("/agb/set_mode", r)
    r.mode = "lqr"
    assert not auth.verify("/agb/set_mode", r)
    t = TriggerImpact.Request(fx=1.0, fy=0.0, duration=1e-3, tag=msgs.LoopTag(sender=1, session=2))
    auth.sign("/agb/trigger_impact", t)
    t.fx = 100.0
    assert not auth.verify("/agb/trigger_impact", t)
