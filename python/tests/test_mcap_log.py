"""The MCAP log of a run (``docs/mcap-log.md``) as the Python ``mcap`` package reads it.

Two logs are checked the same way:

* ``crates/hfmc-sim/tests/data/synthetic.mcap``: four synthetic samples (n = 6, m = 3,
  seven frames) written by the Rust logger (``hfmc_sim::log::McapLogger``); the Rust test
  ``crates/hfmc-sim/tests/mcap_log.rs`` keeps it current (``HFMC_BLESS=1`` rewrites it).
* the log of the real simulation, ``hfmc.scenarios.polish_sphere(t_end=0.05).run()
  .save_mcap(path)`` (skipped while ``hfmc`` has no ``scenarios``), in every compression
  (zstd, the default; lz4; none).

Both are zstd compressed (the synthetic log in chunks of one sample each), so reading them
needs the ``zstandard`` package (a dependency of ``hfmc``).

What is checked: every channel of the spec, with its schema name and encodings, has one
message at every sample, all with the same log time = publish time = round(t·1e9) ns, and
each message is a JSON object with exactly the spec's fields in order; the metadata record
``hfmc.run``; chunk and data-section CRCs (``validate_crcs=True``).

Truncation: a log cut short (a killed run has no summary and no footer) cannot be opened
by the seeking reader that ``make_reader`` returns for a regular file (it reads the footer
first). The streaming reader -- ``make_reader`` on a non-seekable stream, i.e.
``NonSeekingReader`` -- with ``iter_messages(log_time_order=False)`` yields every message
of every chunk that is complete, then raises ``McapError`` (``EndOfFile``, or
``RecordLengthLimitExceeded`` for a chunk whose header the writer had not yet patched) or
``struct.error`` (cut inside a record's 9-byte opcode+length). With the default
``log_time_order=True`` it sorts all messages first and so yields none of them.
"""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import pytest

mcap = pytest.importorskip("mcap")
from mcap.data_stream import ReadDataStream  # noqa: E402
from mcap.exceptions import McapError, RecordLengthLimitExceeded  # noqa: E402
from mcap.reader import NonSeekingReader, make_reader  # noqa: E402
from mcap.records import Chunk, Message  # noqa: E402
from mcap.stream_reader import breakup_chunk  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SYNTHETIC = REPO / "crates" / "hfmc-sim" / "tests" / "data" / "synthetic.mcap"

# topic -> (schema name, fields in order)
CHANNELS: Dict[str, Tuple[str, List[str]]] = {
    "/hfmc/state": ("hfmc.State", ["t", "q", "qd"]),
    "/hfmc/reference": (
        "hfmc.Reference",
        ["t", "q", "qd", "qdd", "position", "rotation", "twist"],
    ),
    "/hfmc/torque": ("hfmc.Torque", ["t", "total", "motion", "force"]),
    "/hfmc/contact": (
        "hfmc.Contact",
        ["t", "lambda", "lambda_ref", "force", "torque", "gap", "axis_angle", "cone_margin"],
    ),
    "/hfmc/tracking": ("hfmc.Tracking", ["t", "e_u", "ed_u", "position", "omega"]),
    "/hfmc/solver": ("hfmc.Solver", ["t", "step", "order", "rhs_evals", "rejected"]),
    "/tf": ("foxglove.FrameTransforms", ["transforms"]),
}
# the 3-D scene channels of a simulation's log: topic -> schema name
SCENE_CHANNELS: Dict[str, str] = {
    "/scene": "foxglove.SceneUpdate",
    "/robot": "foxglove.SceneUpdate",
    "/joint_states": "foxglove.JointStates",
}
TRANSFORM_FIELDS = ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]
STREAM_ERRORS = (McapError, struct.error)


class _Unseekable(io.RawIOBase):
    """A read-only stream that says it cannot seek, so ``make_reader`` streams it."""

    def __init__(self, data: bytes) -> None:
        self._inner = io.BytesIO(data)

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def readinto(self, b: Any) -> int:
        chunk = self._inner.read(len(b))
        b[: len(chunk)] = chunk
        return len(chunk)


def stream(data: bytes) -> Tuple[List[Message], Optional[BaseException]]:
    """Streams the messages of a possibly truncated log; stops at the first error."""
    reader = make_reader(io.BufferedReader(_Unseekable(data)), validate_crcs=True)
    assert isinstance(reader, NonSeekingReader)
    out: List[Message] = []
    try:
        for _schema, _channel, message in reader.iter_messages(log_time_order=False):
            out.append(message)
    except STREAM_ERRORS as e:
        return out, e
    return out, None


def _key(m: Message) -> Tuple[int, int, int, bytes]:
    return (m.channel_id, m.sequence, m.log_time, bytes(m.data))


def check_log(data: bytes, n: Optional[int] = None, m: Optional[int] = None) -> Dict[str, List[dict]]:
    """Checks a complete log; returns the decoded messages per topic, in time order."""
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    summary = reader.get_summary()
    assert summary is not None
    topics = {c.topic: c for c in summary.channels.values()}
    # a simulation's log also has the scene channels (checked in test_scene_log.py)
    scene = {t for t in topics if t in SCENE_CHANNELS}
    assert sorted(set(topics) - scene) == sorted(CHANNELS)
    assert scene in (set(), set(SCENE_CHANNELS)), scene
    for topic, channel in topics.items():
        if topic in scene:
            assert summary.schemas[channel.schema_id].name == SCENE_CHANNELS[topic]
            continue
        schema = summary.schemas[channel.schema_id]
        assert schema.name == CHANNELS[topic][0], topic
        assert schema.encoding == "jsonschema", topic
        assert channel.message_encoding == "json", topic
        doc = json.loads(schema.data)
        assert doc["title"] == schema.name
        assert doc["type"] == "object"
        if topic != "/tf":
            assert doc["required"] == CHANNELS[topic][1]

    metadata = [r for r in reader.iter_metadata() if r.name == "hfmc.run"]
    assert len(metadata) == 1
    assert metadata[0].metadata, "hfmc.run holds the run's parameters"
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in metadata[0].metadata.items())

    by_topic: Dict[str, List[Tuple[int, int, dict]]] = {t: [] for t in CHANNELS}
    n_messages = 0
    for _schema, channel, message in reader.iter_messages():
        assert message.publish_time == message.log_time
        n_messages += 1
        if channel.topic in scene:
            continue
        by_topic[channel.topic].append((message.log_time, message.sequence, json.loads(message.data)))

    # Streaming the whole file also checks the data section CRC (DataEnd record).
    streamed, err = stream(data)
    assert err is None
    assert len(streamed) == n_messages

    times = [lt for lt, _, _ in by_topic["/hfmc/state"]]
    assert times, "at least one sample"
    assert times == sorted(times)
    for topic, messages in by_topic.items():
        assert [lt for lt, _, _ in messages] == times, f"{topic}: one message per sample, same times"
        assert [seq for _, seq, _ in messages] == list(range(len(times))), topic

    if n is None:
        n = len(by_topic["/hfmc/state"][0][2]["q"])
    if m is None:
        m = len(by_topic["/hfmc/contact"][0][2]["lambda"])
    f = n - m
    lengths = {
        "/hfmc/state": {"q": n, "qd": n},
        "/hfmc/reference": {"q": n, "qd": n, "qdd": n, "position": 3, "rotation": 9, "twist": 6},
        "/hfmc/torque": {"total": n, "motion": n, "force": n},
        "/hfmc/contact": {"lambda": m, "lambda_ref": m, "force": 3, "torque": 3},
        "/hfmc/tracking": {"e_u": f, "ed_u": f, "position": 3, "omega": 3},
    }
    decoded: Dict[str, List[dict]] = {}
    for topic, messages in by_topic.items():
        decoded[topic] = [msg for _, _, msg in messages]
        for log_time, _, msg in messages:
            assert list(msg) == CHANNELS[topic][1], f"{topic}: fields in the spec's order"
            if topic == "/tf":
                assert msg["transforms"], "every link's pose"
                for tr in msg["transforms"]:
                    assert list(tr) == TRANSFORM_FIELDS
                    assert tr["timestamp"] == {"sec": log_time // 10**9, "nsec": log_time % 10**9}
                    assert list(tr["translation"]) == ["x", "y", "z"]
                    assert list(tr["rotation"]) == ["x", "y", "z", "w"]
                    q = [tr["rotation"][k] for k in "xyzw"]
                    assert abs(sum(x * x for x in q) - 1.0) < 1e-9, "unit quaternion"
                continue
            assert round(msg["t"] * 1e9) == log_time
            for field, length in lengths.get(topic, {}).items():
                values = msg[field]
                assert isinstance(values, list) and len(values) == length, f"{topic}.{field}"
                assert all(isinstance(x, (int, float)) for x in values), f"{topic}.{field}"
        if topic == "/tf":
            frames = [tuple(tr["child_frame_id"] for tr in msg["transforms"]) for msg in decoded[topic]]
            assert len(set(frames)) == 1, "the same frames at every sample"
    for msg in decoded["/hfmc/solver"]:
        assert isinstance(msg["order"], int) and isinstance(msg["rhs_evals"], int)
        assert isinstance(msg["rejected"], int) and msg["step"] >= 0
    return decoded


def chunk_spans(data: bytes) -> List[Tuple[int, int, int]]:
    """(start, end, number of messages) of every chunk, from the summary's chunk index."""
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert summary is not None
    spans = []
    stream_ = io.BytesIO(data)
    for ci in summary.chunk_indexes:
        stream_.seek(ci.chunk_start_offset + 1 + 8)
        chunk = Chunk.read(ReadDataStream(stream_))
        count = sum(isinstance(r, Message) for r in breakup_chunk(chunk, validate_crc=True))
        spans.append((ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length, count))
    return spans


def check_truncations(data: bytes, offsets: List[int]) -> None:
    """A copy cut at each offset streams exactly the messages of the complete chunks."""
    full, err = stream(data)
    assert err is None
    spans = chunk_spans(data)
    for off in offsets:
        cut = data[:off]
        got, err = stream(cut)
        assert err is not None, f"cut at {off}: the truncation is reported"
        expected = sum(count for _start, end, count in spans if end <= off)
        assert len(got) == expected, f"cut at {off}"
        assert [_key(x) for x in got] == [_key(x) for x in full[: len(got)]]
        for x in got:
            json.loads(x.data)
        # The seeking reader needs the footer: it cannot open a cut file.
        with pytest.raises(Exception):
            list(make_reader(io.BytesIO(cut), validate_crcs=True).iter_messages())


def check_killed_mid_chunk(data: bytes) -> None:
    """A chunk still being written when the process died: its header has the placeholder
    lengths the writer patches when it closes the chunk. Streaming stops there."""
    spans = chunk_spans(data)
    assert len(spans) >= 3
    start, end, _ = spans[len(spans) // 2]
    cut = bytearray(data[: (start + end) // 2])
    assert cut[start] == 0x06  # chunk opcode
    struct.pack_into("<Q", cut, start + 1, 2**64 - 1)  # record length
    struct.pack_into("<QQQI", cut, start + 9, 0, 0, 2**64 - 1, 2**32 - 1)
    got, err = stream(bytes(cut))
    assert isinstance(err, RecordLengthLimitExceeded)
    assert len(got) == sum(count for _s, e, count in spans if e <= start)


# --- the synthetic log written by the Rust logger --------------------------------------------


@pytest.fixture(scope="module")
def synthetic() -> bytes:
    if not SYNTHETIC.is_file():
        pytest.skip(f"{SYNTHETIC} not found (HFMC_BLESS=1 cargo test -p hfmc-sim --test suite -- mcap_log:: writes it)")
    return SYNTHETIC.read_bytes()


def test_synthetic_log_has_every_channel_at_every_sample(synthetic: bytes) -> None:
    decoded = check_log(synthetic, n=6, m=3)
    assert len(decoded["/hfmc/state"]) == 4
    assert [len(msg["transforms"]) for msg in decoded["/tf"]] == [7] * 4
    assert decoded["/tf"][0]["transforms"][0]["parent_frame_id"] == "world"
    reader = make_reader(io.BytesIO(synthetic), validate_crcs=True)
    (meta,) = [r for r in reader.iter_metadata() if r.name == "hfmc.run"]
    assert meta.metadata["robot"] == "paper_arm"


def test_synthetic_log_truncated_keeps_earlier_messages(synthetic: bytes) -> None:
    spans = chunk_spans(synthetic)
    offsets = list(range(0, len(synthetic), 97))
    for _start, end, _count in spans:
        offsets += [end - 1, end, end + 1, end + 5, end + 9, end + 30]
    check_truncations(synthetic, offsets)
    check_killed_mid_chunk(synthetic)


# --- the real simulation's log ---------------------------------------------------------------


def test_polish_sphere_log(tmp_path: Path) -> None:
    np = pytest.importorskip("numpy")
    hfmc = pytest.importorskip("hfmc")
    if not hasattr(hfmc, "scenarios"):
        pytest.skip("hfmc has no `scenarios` yet (the simulation issue): nothing writes a real log")
    res = hfmc.scenarios.polish_sphere(t_end=0.05).run()
    path = tmp_path / "polish_sphere.mcap"
    # chunks of 16 kB (the default, 1 MiB, puts these 51 samples in one chunk): several
    # zstd chunks to cut below
    res.save_mcap(path, chunk_bytes=16384)
    data = path.read_bytes()
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 4
    assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}

    k, n = res.q.shape
    m = res.lam.shape[1]
    decoded = check_log(data, n=n, m=m)
    assert len(decoded["/hfmc/state"]) == k == len(res.t)

    def column(topic: str, field: str) -> Any:
        return np.array([msg[field] for msg in decoded[topic]], dtype=float)

    close = dict(rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(column("/hfmc/state", "t"), res.t, **close)
    np.testing.assert_allclose(column("/hfmc/state", "q"), res.q, **close)
    np.testing.assert_allclose(column("/hfmc/state", "qd"), res.qd, **close)
    np.testing.assert_allclose(column("/hfmc/reference", "q"), res.q_ref, **close)
    np.testing.assert_allclose(column("/hfmc/torque", "total"), res.tau, **close)
    np.testing.assert_allclose(column("/hfmc/torque", "motion"), res.tau_motion, **close)
    np.testing.assert_allclose(column("/hfmc/torque", "force"), res.tau_force, **close)
    np.testing.assert_allclose(column("/hfmc/contact", "lambda"), res.lam, **close)
    np.testing.assert_allclose(column("/hfmc/contact", "lambda_ref"), res.lam_ref, **close)
    np.testing.assert_allclose(column("/hfmc/contact", "force"), res.force, **close)
    np.testing.assert_allclose(column("/hfmc/contact", "torque"), res.torque, **close)
    np.testing.assert_allclose(column("/hfmc/contact", "gap"), res.gap, **close)
    np.testing.assert_allclose(column("/hfmc/contact", "axis_angle"), res.axis_angle, **close)
    np.testing.assert_allclose(column("/hfmc/tracking", "e_u"), res.e_u, **close)
    np.testing.assert_allclose(column("/hfmc/tracking", "ed_u"), res.ed_u, **close)
    np.testing.assert_allclose(column("/hfmc/tracking", "omega"), res.omega, **close)
    for t, msg in zip(res.t, decoded["/hfmc/state"]):
        assert msg["t"] == pytest.approx(t, rel=1e-12, abs=1e-15)
    rhs = [msg["rhs_evals"] for msg in decoded["/hfmc/solver"]]
    rejected = [msg["rejected"] for msg in decoded["/hfmc/solver"]]
    assert rhs == sorted(rhs) and rejected == sorted(rejected), "counters from the start of the run"
    assert rhs[-1] <= res.stats["rhs_evals"]

    # A copy cut in the middle still yields the earlier messages.
    spans = chunk_spans(data)
    middle_start, middle_end, _ = spans[len(spans) // 2]
    check_truncations(data, [len(data) // 2, (middle_start + middle_end) // 2, middle_end])
    got, _ = stream(data[: len(data) // 2])
    assert got, "half the file holds samples"


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_every_compression_reads_back_alike(tmp_path: Path, compression: str) -> None:
    """save_mcap's compressions (zstd, the default; lz4; none) give the same messages, read
    by the seeking and the streaming reader and by hfmc.log.load_mcap."""
    np = pytest.importorskip("numpy")
    hfmc = pytest.importorskip("hfmc")
    from hfmc.log import load_mcap

    res = hfmc.scenarios.polish_sphere(t_end=0.05).run()
    ref_path = tmp_path / "default.mcap"
    res.save_mcap(ref_path)
    path = tmp_path / f"{compression}.mcap"
    res.save_mcap(path, compression=compression)
    ref, data = ref_path.read_bytes(), path.read_bytes()
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None
    want = {"zstd": "zstd", "lz4": "lz4", "none": ""}[compression]
    assert {ci.compression for ci in summary.chunk_indexes} == {want}
    assert len(summary.chunk_indexes) == 2, "schemas, then every sample in one chunk"
    if compression == "zstd":
        assert data == ref, "zstd is the default"
    else:
        assert len(data) > len(ref), "zstd is the smallest"

    def messages(b: bytes) -> List[Tuple[int, int, int, bytes]]:
        return [_key(m) for _s, _c, m in make_reader(io.BytesIO(b), validate_crcs=True).iter_messages()]

    assert messages(data) == messages(ref)
    streamed, err = stream(data)
    assert err is None and [_key(m) for m in streamed] == messages(ref)
    loaded = load_mcap(path)
    np.testing.assert_array_equal(loaded.q, res.q)
    np.testing.assert_array_equal(loaded.lam, res.lam)
    with pytest.raises(hfmc.InputError, match="compression"):
        res.save_mcap(tmp_path / "x.mcap", compression="gzip")
    with pytest.raises(hfmc.InputError, match="chunk_bytes"):
        res.save_mcap(tmp_path / "x.mcap", chunk_bytes=0)


def test_a_missing_decompressor_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without ``zstandard`` a zstd log is not read as empty: ImportError names the package."""
    from hfmc.log import load_mcap, read_metadata

    import mcap.stream_reader

    monkeypatch.setattr(mcap.stream_reader, "zstandard", None)
    with pytest.raises(ImportError, match="zstandard"):
        load_mcap(SYNTHETIC)
    # the metadata record is not in a chunk: it reads without the decompressor
    assert read_metadata(SYNTHETIC).get("robot") == "paper_arm"
