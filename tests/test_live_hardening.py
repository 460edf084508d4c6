"""Hostile and broken Spark-DSG input (issue 22): messages fed to live's message handling in-process (the
part after receiving), files through ``io.dsg`` and the CLI, and CURVE on live's PUB socket. Crafted cases
(deep JSON, empty graphs, a missing layer, a huge declared length) are generated here; a case that would
crash the process runs in a subprocess, so a regression cannot take pytest down with it."""

from __future__ import annotations

import os
import random
import struct
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path
from typing import Any

import pytest

spark_dsg = pytest.importorskip("spark_dsg")
zmq = pytest.importorskip("zmq")
pytest.importorskip("hypothesis")

from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from zmq import auth as zmq_auth  # noqa: E402

from beliefscene.core.errors import BeliefSceneError, BeliefSceneWarning  # noqa: E402
from beliefscene.io.dsg import from_dsg, load_graph  # noqa: E402
from beliefscene.io.dsg_guard import bounded_memory, json_depth  # noqa: E402
from beliefscene.io.scene_json import MAX_ROOMS  # noqa: E402
from beliefscene.pipeline.live import LiveState, complete_message, open_sockets  # noqa: E402
from dsg_graphs import L, S, hydra_graph  # noqa: E402

SOURCE = "tcp://127.0.0.1:1"
DEEP = 100_000
SUBPROCESS_TIMEOUT_S = 60
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")])}


# ------------------------------------------------------------------------------------ crafted messages


def _string(text: bytes) -> bytes:
    """A string of spark_dsg's binary format: ``0xdd``, the little-endian length, the bytes."""
    return b"\xdd" + struct.pack("<I", len(text)) + text


def deep_message(depth: int = DEEP) -> bytes:
    """An empty graph whose metadata JSON nests ``depth`` deep (a stack overflow in spark_dsg's decoder)."""
    empty = spark_dsg.DynamicSceneGraph(True).to_binary()
    at = empty.rfind(_string(b"{}"))
    return empty[:at] + _string(b"[" * depth + b"]" * depth) + empty[at + len(_string(b"{}")) :]


def without_objects_layer() -> Any:
    graph = hydra_graph(2)
    graph.remove_layer(graph.get_layer_key(L.OBJECTS).layer)
    return graph


def file_header() -> bytes:
    """The bytes a ``.sparkdsg`` file holds before the graph's binary message."""
    graph = spark_dsg.DynamicSceneGraph(True)
    path = Path(os.environ.get("TMPDIR", "/tmp")) / f"header-{os.getpid()}.sparkdsg"
    graph.save(str(path))
    data = path.read_bytes()
    path.unlink()
    return data[: len(data) - len(graph.to_binary())]


def huge_length_message() -> bytes:
    """A real message whose eighth empty array declares 2^26 elements, which spark_dsg allocates and fills
    before it finds the buffer too short (3.6 GB and 3.6 s without ``bounded_memory``)."""
    message = hydra_graph(3).to_binary()
    empty = _string(b"")
    at = -1
    for _ in range(8):
        at = message.index(empty, at + 1)
    return message[:at] + b"\xdd" + struct.pack("<I", 1 << 26) + message[at + 5 :]


def run_python(code: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S, env=ENV, cwd=cwd)  # fmt: skip


@pytest.fixture(scope="module")
def predictor() -> Any:
    from beliefscene.learning.inference import load_run

    return load_run(None)


# ------------------------------------------------------------------------------------ the crash cases


def test_the_deep_message_crashes_spark_dsg_itself(tmp_path: Path) -> None:
    """The fixture is real: spark_dsg decodes it, then dies re-encoding it (as live's publishing does) or
    reading its metadata, so live must refuse it before decoding."""
    (tmp_path / "deep.bin").write_bytes(deep_message())
    done = run_python("import spark_dsg; spark_dsg.DynamicSceneGraph.from_binary(open('deep.bin', 'rb').read())"
                      ".to_binary()", tmp_path)  # fmt: skip
    assert done.returncode < 0 or done.returncode > 128, (done.returncode, done.stderr[-500:])


def test_a_deeply_nested_message_is_skipped(tmp_path: Path) -> None:
    (tmp_path / "deep.bin").write_bytes(deep_message())
    done = run_python(f"""
        from beliefscene.pipeline.live import LiveState, complete_message
        state = LiveState()
        assert complete_message(open('deep.bin', 'rb').read(), None, state, {SOURCE!r}) is None
        print('skipped', state.skipped, 'versions', state.versions)
    """, tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "skipped 1 versions 0" in done.stdout
    assert "not a Spark-DSG graph message, skipped (JSON metadata nested too deeply" in done.stderr


@pytest.mark.parametrize("suffix", [".sparkdsg", ".json"])
def test_deeply_nested_files_are_one_clear_error(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"deep{suffix}"
    if suffix == ".json":
        path.write_text('{"SPARK_DSG_header": {"version": {"major": 1, "minor": 1, "patch": 3}}, "metadata": '
                        + "[" * DEEP + "]" * DEEP + "}")  # fmt: skip
    else:
        path.write_bytes(file_header() + deep_message())
    command = [sys.executable, "-m", "beliefscene.cli.main", "convert", str(path), "--out", str(tmp_path / "o.json")]
    done = subprocess.run(command, capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert done.returncode == 2, (done.returncode, done.stderr[-2000:])
    assert f"error: {path}: JSON metadata nested too deeply" in done.stderr and "Traceback" not in done.stderr


def test_a_huge_declared_length_fails_at_once(tmp_path: Path) -> None:
    """Without ``bounded_memory`` the decoder fills 3.6 GB for seconds (the subprocess is capped at 8 GiB)."""
    (tmp_path / "huge.bin").write_bytes(huge_length_message())
    done = run_python(f"""
        import resource, time
        resource.setrlimit(resource.RLIMIT_AS, (8 << 30, resource.RLIM_INFINITY))
        from beliefscene.pipeline.live import LiveState, complete_message
        state, start = LiveState(), time.perf_counter()
        assert complete_message(open('huge.bin', 'rb').read(), None, state, {SOURCE!r}) is None
        print('seconds', time.perf_counter() - start, 'skipped', state.skipped)
    """, tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "declares more data than it holds" in done.stderr and "skipped 1" in done.stdout
    assert float(done.stdout.split()[1]) < 2.0


def test_bounded_memory_refuses_a_large_allocation_and_restores_the_limit() -> None:
    resource = pytest.importorskip("resource")
    before = resource.getrlimit(resource.RLIMIT_AS)
    with pytest.raises(MemoryError), bounded_memory(0):
        bytearray(3 << 30)
    assert resource.getrlimit(resource.RLIMIT_AS) == before


# ------------------------------------------------------------------------------------ decoding errors


def _first_flip(message: bytes, error: type[Exception]) -> bytes:
    """The first flip of a low bit of an array length in ``message`` that makes spark_dsg raise ``error``."""
    for at in range(1, len(message)):
        if message[at - 1] != 0xDD:
            continue
        for bit in range(3):
            flipped = message[:at] + bytes([message[at] ^ (1 << bit)]) + message[at + 1 :]
            try:
                with bounded_memory(len(flipped)):
                    spark_dsg.DynamicSceneGraph.from_binary(flipped)
            except error:
                return flipped
            except Exception:
                continue
    raise AssertionError(f"no flip raises {error.__name__}")


def test_an_index_error_from_the_decoder_is_a_skipped_message(capsys: pytest.CaptureFixture[str]) -> None:
    state = LiveState()
    assert complete_message(_first_flip(hydra_graph(1).to_binary(), IndexError), None, state, SOURCE) is None
    assert (state.skipped, state.versions) == (1, 0)
    assert "not a Spark-DSG graph message, skipped (IndexError" in capsys.readouterr().err


def test_garbage_is_counted_apart_from_versions(predictor: Any) -> None:
    state = LiveState()
    for message in (b"\x00garbage", b"", hydra_graph(2).to_binary()[:100]):
        assert complete_message(message, predictor, state, SOURCE) is None
    outcome = complete_message(hydra_graph(2).to_binary(), predictor, state, SOURCE)
    assert outcome is not None and outcome.line.startswith("version 1: 2 rooms")
    assert (state.versions, state.skipped) == (1, 3)


@pytest.mark.parametrize("cut", [0.1, 0.5, 0.99])
def test_a_truncated_sparkdsg_file_is_one_error(tmp_path: Path, cut: float) -> None:
    from beliefscene.cli.main import main

    whole = tmp_path / "whole.sparkdsg"
    hydra_graph(3).save(str(whole))
    path = tmp_path / "cut.sparkdsg"
    data = whole.read_bytes()
    path.write_bytes(data[: int(len(data) * cut)])
    with pytest.raises(BeliefSceneError, match="not a readable Spark-DSG scene graph") as error:
        load_graph(path)
    assert str(path) in str(error.value)
    assert main(["convert", str(path), "--out", str(tmp_path / "out.json")]) == 2


# ------------------------------------------------------------------------------------ empty graphs, missing layers


def test_an_empty_graph_is_an_empty_building(predictor: Any) -> None:
    with pytest.raises(BeliefSceneError, match="empty building"):
        from_dsg(spark_dsg.DynamicSceneGraph(True))
    with pytest.raises(BeliefSceneError, match="empty building"):
        from_dsg(spark_dsg.DynamicSceneGraph())
    state = LiveState()
    outcome = complete_message(spark_dsg.DynamicSceneGraph(True).to_binary(), predictor, state, SOURCE)
    assert outcome is not None and "not completed, published unchanged" in outcome.line and state.versions == 1


def test_a_missing_objects_layer_is_read_as_an_empty_one(predictor: Any, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.warns(BeliefSceneWarning, match="no OBJECTS layer; read as an empty one"):
        scene = from_dsg(without_objects_layer())
    assert len(scene.rooms) == 2 and scene.num_objects == 0
    state = LiveState()  # the writer adds the layer for the predicted nodes
    outcome = complete_message(without_objects_layer().to_binary(), predictor, state, SOURCE)
    assert outcome is not None and (state.versions, state.skipped) == (1, 0)
    assert outcome.graph.has_layer(L.OBJECTS) and outcome.graph.get_layer(L.OBJECTS).num_nodes() > 0
    assert f"warning: {SOURCE}: the graph has no OBJECTS layer" in capsys.readouterr().err  # tcp:// whole


def test_a_missing_rooms_layer_is_an_empty_building() -> None:
    graph = hydra_graph(2)
    graph.remove_layer(graph.get_layer_key(L.ROOMS).layer)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(BeliefSceneError, match="empty building"):
            from_dsg(graph)
    assert any("no ROOMS layer" in str(w.message) for w in caught)


def test_too_many_rooms_are_refused_before_any_work() -> None:
    graph = spark_dsg.DynamicSceneGraph()
    for i in range(MAX_ROOMS + 1):
        graph.add_node(L.ROOMS, S("R", i), spark_dsg.RoomNodeAttributes())
    start = time.perf_counter()
    with pytest.raises(BeliefSceneError, match=f"{MAX_ROOMS + 1} rooms: more than the limit"):
        from_dsg(graph)
    assert time.perf_counter() - start < 0.5


# ------------------------------------------------------------------------------------ the depth scan


def test_the_depth_scan_reads_json_in_messages_and_never_counts_less() -> None:
    assert json_depth(deep_message(70)) >= 70
    assert json_depth(hydra_graph(50).to_binary()) <= 64
    assert json_depth(b'["]]]]"' + b"[" * 80) >= 80  # brackets inside strings do not hide real ones
    assert json_depth(b"[" * 80 + b"\x00" + b"]" * 80) >= 80
    assert json_depth(bytes(random.Random(0).randbytes(1 << 20))) <= 64


# ------------------------------------------------------------------------------------ fuzz


REAL = [hydra_graph(1).to_binary(), hydra_graph(3).to_binary()]
CRAFTED = [deep_message(), spark_dsg.DynamicSceneGraph(True).to_binary()]


@st.composite
def mutated(draw: st.DrawFn) -> bytes:
    """A real message with bit flips, a cut, a splice of random bytes or of another message, or a crafted one."""
    message = bytearray(draw(st.sampled_from(REAL)))
    kind = draw(st.sampled_from(["flip", "cut", "splice", "graft", "crafted"]))
    if kind == "crafted":
        return bytes(draw(st.sampled_from([*CRAFTED, without_objects_layer().to_binary()])))
    at = draw(st.integers(0, len(message) - 1))
    if kind == "flip":
        for bit in draw(st.lists(st.integers(0, 8 * len(message) - 1), min_size=1, max_size=8)):
            message[bit // 8] ^= 1 << (bit % 8)
    elif kind == "cut":
        del message[at:]
    else:
        end = draw(st.integers(at, min(len(message), at + 64)))
        other = draw(st.sampled_from(REAL))
        graft = draw(st.binary(max_size=16)) if kind == "splice" else other[at : at + draw(st.integers(0, 256))]
        message[at:end] = graft
    return bytes(message)


@given(st.lists(mutated(), min_size=4, max_size=4))
def test_fuzz_live_survives_every_message(predictor: Any, messages: list[bytes]) -> None:
    """Every outcome is a published graph or a skipped message; nothing raises (the deep case runs
    in-process here: the guard must hold, as the subprocess test above shows)."""
    state = LiveState()
    for message in messages:
        outcome = complete_message(message, predictor, state, SOURCE)
        assert outcome is not None or state.skipped > 0
    assert state.versions + state.skipped == len(messages)


# ------------------------------------------------------------------------------------ CURVE


def _subscriber(context: Any, url: str, keys: Path | None, server_public: bytes) -> Any:
    socket = context.socket(zmq.SUB)
    socket.setsockopt(zmq.LINGER, 0)
    if keys is not None:
        socket.curve_publickey, socket.curve_secretkey = zmq_auth.load_certificate(keys)
        socket.curve_serverkey = server_public
    socket.setsockopt_string(zmq.SUBSCRIBE, "")
    socket.connect(url)
    return socket


def test_curve_serves_only_clients_with_a_key(tmp_path: Path) -> None:
    import socket as stdlib_socket

    (tmp_path / "clients").mkdir()
    _, server_secret = zmq_auth.create_certificates(tmp_path, "server")
    client_public, client_secret = zmq_auth.create_certificates(tmp_path, "client")
    os.replace(client_public, tmp_path / "clients" / "client.key")
    with stdlib_socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    url = f"tcp://127.0.0.1:{port}"
    sockets = open_sockets("tcp://127.0.0.1:1", url, curve_keys=tmp_path)
    server_public, _ = zmq_auth.load_certificate(server_secret)
    context = zmq.Context()
    try:
        allowed = _subscriber(context, url, Path(client_secret), server_public)
        stranger = _subscriber(context, url, None, server_public)
        message = hydra_graph(2).to_binary()
        deadline = time.monotonic() + 10
        while not allowed.poll(100):
            assert time.monotonic() < deadline, "the client with the key received nothing"
            sockets.publisher.send(message)
        graph = spark_dsg.DynamicSceneGraph.from_binary(allowed.recv())
        assert len(list(graph.get_layer(L.ROOMS).nodes)) == 2
        for _ in range(5):
            sockets.publisher.send(message)
        assert not stranger.poll(500)
    finally:
        context.destroy(linger=0)
        sockets.close()


@pytest.mark.parametrize(
    ("content", "message"),
    [(b"hello, this is a text file\n", "the file holds text"), (b"", "empty file"),
     ("caf\u00e9 menu ".encode() * 60, "the file holds text")],
)  # fmt: skip
def test_a_file_that_is_no_binary_graph_says_what_it_holds(tmp_path: Path, content: bytes, message: str) -> None:
    """Issue 21: a text file given as a graph was 'an unsupported legacy version of Spark DSG (1.0.0)'."""
    path = tmp_path / "graph.sparkdsg"
    path.write_bytes(content)
    with pytest.raises(BeliefSceneError, match=message):
        load_graph(path)


def test_a_real_binary_graph_passes_the_content_check(tmp_path: Path) -> None:
    from beliefscene.io.dsg import BINARY_HEADER, content_problem

    path = tmp_path / "graph.sparkdsg"
    spark_dsg.DynamicSceneGraph().save(str(path))
    assert path.read_bytes().startswith(BINARY_HEADER) and content_problem(path.read_bytes(), False) is None
    assert load_graph(path) is not None
