"""The CRTK/UDP protocol: every message of docs/devices.md round-trips, every kind of
bad datagram is recognised (never an exception other than BadMessage), the address rule
and the non-blocking endpoint."""

import json
import socket
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexteleop.errors import ParameterError
from flexteleop.runtime.devices.crtk import (
    DROP_KINDS,
    MAX_DATAGRAM_BYTES,
    BadMessage,
    SequenceTracker,
    decode_master_message,
    decode_servo_reply,
    encode_master_message,
    encode_servo_reply,
    encode_state_command,
)
from flexteleop.runtime.devices.udp import (
    NonLoopbackWarning,
    UdpEndpoint,
    is_loopback,
    parse_address,
)

# The three messages exactly as the issue and docs/devices.md print them.
ISSUE_CP = (b'{"seq": 17, "measured_cp": {"Timestamp": 12.345, "Valid": true, "Position": '
            b'{"Translation": [0.01, 0.0, 0.05], "Rotation": [[1,0,0],[0,1,0],[0,0,1]]}}}')
ISSUE_CV = (b'{"seq": 17, "measured_cv": {"Timestamp": 12.345, "Valid": true, '
            b'"Velocity": [0,0,0], "AngularVelocity": [0,0,0]}}')
ISSUE_CMD = b'{"seq": 3, "state_command": "enable"}'


def test_issue_messages_decode():
    m = decode_master_message(ISSUE_CP)
    assert (m.seq, m.timestamp, m.position) == (17, 12.345, (0.01, 0.0, 0.05))
    assert m.rotation == (1, 0, 0, 0, 1, 0, 0, 0, 1)
    assert decode_master_message(ISSUE_CV).velocity == (0.0, 0.0, 0.0)
    assert decode_master_message(ISSUE_CMD).state_command == "enable"
    both = json.loads(ISSUE_CP)
    both["measured_cv"] = json.loads(ISSUE_CV)["measured_cv"]
    m2 = decode_master_message(json.dumps(both).encode())
    assert m2.position == (0.01, 0.0, 0.05) and m2.velocity == (0.0, 0.0, 0.0)


def test_reply_layout_is_the_issue_s():
    data = encode_servo_reply(5, 1.5, [0.25, -1.0, 0.0], "ENABLED")
    obj = json.loads(data)
    assert obj == {"seq": 5, "servo_cf": {"Timestamp": 1.5, "Valid": True,
                                          "Force": [0.25, -1.0, 0.0], "Torque": [0.0, 0.0, 0.0]},
                   "operating_state": "ENABLED"}
    rep = decode_servo_reply(data)
    assert rep.force == (0.25, -1.0, 0.0) and rep.operating_state == "ENABLED"


@given(st.integers(0, 2**40), st.floats(-1e3, 1e3), st.lists(st.floats(-1, 1), min_size=3,
                                                             max_size=3))
def test_master_message_round_trip(seq, t, pos):
    m = decode_master_message(encode_master_message(seq, t, pos, [0.1, 0.2, 0.3]))
    assert m.seq == seq and m.timestamp == t and m.position == tuple(pos)
    assert m.velocity == (0.1, 0.2, 0.3)


def _cp(**over):
    obj = json.loads(ISSUE_CP)
    obj.update(over)
    return obj


def _enc(obj):
    return json.dumps(obj).encode()


BAD = {
    "malformed": [
        b"not json", b"\xff\xfe", b"[1, 2, 3]", b'{"seq": 1}', b'{"measured_cp": {}}',
        _enc(_cp(seq=-1)), _enc(_cp(seq=1.5)), _enc(_cp(seq=True)),
        b'{"seq": 1, "state_command": "jump"}',
        b'{"seq": 1, "measured_cp": {"Timestamp": 1, "Valid": 1, "Position": '
        b'{"Translation": [0, 0, 0]}}}',
        b'{"seq": 1, "measured_cp": {"Timestamp": 1, "Valid": true, "Position": '
        b'{"Translation": ["a", 0, 0]}}}',
        b'{"seq": 1, "measured_cp": {"Valid": true, "Position": {"Translation": [0, 0, 0]}}}',
        b"[" * 4000,  # nesting deeper than the JSON parser's recursion limit
    ],
    "non_finite": [
        ISSUE_CP.replace(b"0.01", b"NaN"), ISSUE_CP.replace(b"0.01", b"Infinity"),
        ISSUE_CP.replace(b"0.01", b"-Infinity"), ISSUE_CP.replace(b"0.01", b"1e999"),
        ISSUE_CP.replace(b"12.345", b"NaN"),
    ],
    "wrong_size": [
        ISSUE_CP.replace(b"[0.01, 0.0, 0.05]", b"[0.01, 0.0]"),
        ISSUE_CP.replace(b"[0.01, 0.0, 0.05]", b"[0.01, 0.0, 0.05, 1]"),
        ISSUE_CP.replace(b"[[1,0,0],[0,1,0],[0,0,1]]", b"[[1,0,0],[0,1,0]]"),
        ISSUE_CP.replace(b"[[1,0,0],[0,1,0],[0,0,1]]", b"[[1,0],[0,1,0],[0,0,1]]"),
        ISSUE_CV.replace(b'"Velocity": [0,0,0]', b'"Velocity": [0]'),
    ],
    "unknown_key": [
        _enc(_cp(extra=1)), ISSUE_CP.replace(b'"Valid"', b'"Valid": true, "Bogus"'),
        ISSUE_CMD.replace(b'"seq"', b'"servo_cf": 1, "seq"'),
    ],
    "oversized": [ISSUE_CP + b" " * MAX_DATAGRAM_BYTES],
    "invalid": [ISSUE_CP.replace(b"true", b"false")],
}


@pytest.mark.parametrize(("kind", "data"), [(k, d) for k, ds in BAD.items() for d in ds])
def test_each_bad_datagram_is_its_kind(kind, data):
    with pytest.raises(BadMessage) as info:
        decode_master_message(data)
    assert info.value.kind == kind


@given(st.binary(max_size=300))
def test_random_bytes_never_crash(data):
    try:
        decode_master_message(data)
    except BadMessage as exc:
        assert exc.kind in DROP_KINDS


@given(st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(),
                    lambda c: st.lists(c) | st.dictionaries(st.text(), c), max_leaves=20))
def test_random_json_never_crashes(obj):
    try:
        decode_master_message(json.dumps(obj).encode())
    except BadMessage as exc:
        assert exc.kind in DROP_KINDS


def test_sequence_numbers_are_per_sender():
    tr = SequenceTracker()
    tr.check("a", 5)
    tr.check("b", 1)  # another sender has its own counter
    with pytest.raises(BadMessage, match="duplicate"):
        tr.check("a", 5)
    with pytest.raises(BadMessage, match="stale"):
        tr.check("a", 4)
    tr.check("a", 9)  # a gap (loss) is accepted
    tr.forget("a")
    tr.check("a", 0)


def test_state_commands_encode():
    assert decode_master_message(encode_state_command(4, "pause")).state_command == "pause"
    with pytest.raises(BadMessage):
        encode_state_command(1, "explode")


def test_addresses_are_loopback_unless_allowed():
    assert parse_address("127.0.0.1:0") == ("127.0.0.1", 0)
    assert parse_address(":5000") == ("127.0.0.1", 5000)
    assert parse_address("localhost") == ("localhost", 47000)
    assert is_loopback("::1") and is_loopback("127.1.2.3") and not is_loopback("10.0.0.1")
    with pytest.raises(ParameterError, match="allow-remote"):
        parse_address("0.0.0.0:5000")
    with pytest.warns(NonLoopbackWarning, match="not loopback"):
        assert parse_address("0.0.0.0:5000", allow_remote=True) == ("0.0.0.0", 5000)
    for bad in ("127.0.0.1:http", "127.0.0.1:70000"):
        with pytest.raises(ParameterError, match="listen"):
            parse_address(bad)


def test_endpoint_never_blocks_and_sees_oversized_datagrams():
    with UdpEndpoint("127.0.0.1", 0) as ep, socket.socket(socket.AF_INET,
                                                          socket.SOCK_DGRAM) as client:
        assert ep.poll() == []  # nothing waiting: returns at once
        client.sendto(ISSUE_CMD, ep.address)
        client.sendto(b"x" * (MAX_DATAGRAM_BYTES + 100), ep.address)
        got = []
        for _ in range(200):  # bounded wait (1 s) for loopback delivery
            got += ep.poll()
            if len(got) == 2:
                break
            time.sleep(0.005)
        assert [d for d, _ in got][0] == ISSUE_CMD
        with pytest.raises(BadMessage) as info:
            decode_master_message(got[1][0])
        assert info.value.kind == "oversized"
        assert ep.send(b"{}", client.getsockname())


def test_docs_quote_the_code_s_defaults():
    from pathlib import Path

    from flexteleop.runtime.clock import WallClock
    from flexteleop.runtime.safety import SafetyConfig

    doc = (Path(__file__).parents[2] / "docs" / "devices.md").read_text()
    c = SafetyConfig()
    assert f"at most **{MAX_DATAGRAM_BYTES} bytes**" in doc
    assert f"for more than {c.watchdog_s * 1e3:g} ms" in doc
    assert f"saturated to {c.max_master_force_N:g} N in norm" in doc
    assert f"saturated to {c.max_slave_force_N:g} N" in doc
    assert f"faster than {c.max_slave_speed_m_s:g} m/s" in doc
    v = c.max_joint_speed
    assert f"({v[0]:g} rad/s, {v[1]:g} rad/s, {v[2]:g} m/s)" in doc
    assert f"({c.overrun_streak} deadline misses in a row" in doc
    assert f"until {WallClock(1e-3)._spin_ns * 1e-6:g} ms before the deadline" in doc


def _padded(n_bytes):
    """The issue's pose message padded with trailing JSON whitespace to ``n_bytes``."""
    data = ISSUE_CP + b" " * (n_bytes - len(ISSUE_CP))
    assert len(data) == n_bytes
    return data


def test_exactly_the_documented_maximum_is_accepted_one_byte_more_dropped():
    # docs/devices.md: "at most **4096 bytes**" - the number as written, not the constant
    assert decode_master_message(_padded(4096)).position == (0.01, 0.0, 0.05)
    with pytest.raises(BadMessage) as info:
        decode_master_message(_padded(4097))
    assert info.value.kind == "oversized"


def test_endpoint_delivers_the_maximum_whole_and_one_byte_more_as_oversized():
    # a receive buffer of exactly the maximum would cut 4097 bytes to a valid 4096
    with UdpEndpoint("127.0.0.1", 0) as ep, socket.socket(socket.AF_INET,
                                                          socket.SOCK_DGRAM) as client:
        client.sendto(_padded(4096), ep.address)
        client.sendto(_padded(4097), ep.address)
        got = []
        for _ in range(200):  # bounded wait (1 s) for loopback delivery
            got += ep.poll()
            if len(got) == 2:
                break
            time.sleep(0.005)
        assert [len(d) for d, _ in got] == [4096, 4097]
        assert decode_master_message(got[0][0]).seq == 17
        with pytest.raises(BadMessage) as info:
            decode_master_message(got[1][0])
        assert info.value.kind == "oversized"
