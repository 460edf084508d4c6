"""The ollama and openai providers against a local fake server speaking the real HTTP protocols."""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import pytest

from beliefscene.core.errors import BeliefSceneError
from beliefscene.ontology import QueryCache, build_ontology
from beliefscene.ontology.providers import OllamaProvider, OpenAIProvider, parse_answer

pytest.importorskip("openai")
pytest.importorskip("ollama")

ROOMS = ("bathroom", "kitchen")
CLASSES = ("toilet", "stove", "dining_table")
GOOD = {
    "bathroom": json.dumps({"toilet": 0.95, "stove": 0.01, "dining_table": "2%"}),
    "kitchen": "Sure! ```json\n" + json.dumps({"Toilet": 0, "stove": 0.9, "dining table": 60}) + "\n```",
}


class FakeServer:
    """Answers chat requests from ``answers`` (room -> content, or a list consumed in order)."""

    def __init__(self, answers: dict[str, Any]):
        self.answers = answers
        self.requests: list[dict[str, Any]] = []
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: Any) -> None:
                pass

            def do_POST(self) -> None:
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                fake.requests.append({"path": self.path, "body": body})
                prompt = body["messages"][-1]["content"]
                room = next(r for r in fake.answers if f" {r}" in prompt)
                answer = fake.answers[room]
                content = answer.pop(0) if isinstance(answer, list) else answer
                if self.path == "/v1/chat/completions":
                    reply: dict[str, Any] = {
                        "id": "chatcmpl-1", "object": "chat.completion", "created": 1, "model": body["model"],
                        "choices": [{"index": 0, "finish_reason": "stop",
                                     "message": {"role": "assistant", "content": content}}],
                        "usage": {"prompt_tokens": 10, "completion_tokens": 10, "total_tokens": 20},
                    }  # fmt: skip
                elif self.path == "/api/chat":
                    reply = {
                        "model": body["model"], "created_at": "2025-01-01T00:00:00Z",
                        "message": {"role": "assistant", "content": content},
                        "done": True, "done_reason": "stop", "total_duration": 1, "eval_count": 10,
                    }  # fmt: skip
                else:
                    self.send_error(404)
                    return
                data = json.dumps(reply).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, args=(0.05,), daemon=True)

    def __enter__(self) -> FakeServer:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def server() -> Iterator[FakeServer]:
    with FakeServer(dict(GOOD)) as fake:
        yield fake


def _provider(kind: str, url: str) -> OllamaProvider | OpenAIProvider:
    if kind == "openai":
        return OpenAIProvider("fake-model", f"{url}/v1", timeout_s=5, backoff_s=0)
    return OllamaProvider("fake-model", url, timeout_s=5, backoff_s=0)


@pytest.mark.parametrize("kind", ["openai", "ollama"])
def test_build_with_chat_server(kind: str, server: FakeServer, tmp_path: Path) -> None:
    provider = _provider(kind, f"http://127.0.0.1:{server.port}")
    cache = QueryCache(tmp_path / "cache.json")
    omega = build_ontology(provider, ROOMS, CLASSES, cache, command="test", progress=False)
    assert omega.value("bathroom", "toilet") == 0.95 and omega.value("bathroom", "dining_table") == 0.02
    assert omega.value("kitchen", "toilet") == 0.0 and omega.value("kitchen", "dining_table") == 0.6
    assert omega.provenance["provider"] == kind and omega.provenance["model"] == "fake-model"
    request = server.requests[0]
    assert request["path"] == ("/v1/chat/completions" if kind == "openai" else "/api/chat")
    if kind == "openai":
        assert request["body"]["response_format"] == {"type": "json_object"}
    else:
        assert request["body"]["format"] == "json"
    again = build_ontology(provider, ROOMS, CLASSES, QueryCache(tmp_path / "cache.json"), progress=False)
    assert len(server.requests) == 2  # the second build came from the cache file
    assert (again.matrix == omega.matrix).all()


@pytest.mark.parametrize("kind", ["openai", "ollama"])
def test_nonsense_is_retried_then_fails_clearly(kind: str, server: FakeServer) -> None:
    server.answers["bathroom"] = ["I think a toilet.", json.dumps({"toilet": 0.9, "stove": 0.1, "dining_table": 0.2})]
    provider = _provider(kind, f"http://127.0.0.1:{server.port}")
    assert provider.score("bathroom", CLASSES) == [0.9, 0.1, 0.2]  # one retry repaired it
    server.answers["kitchen"] = ["no", '{"toilet": 0.1}', '{"toilet": "lots", "stove": 1, "dining_table": 0}']
    with pytest.raises(BeliefSceneError) as info:
        provider.score("kitchen", CLASSES)
    message = str(info.value)
    assert str(server.port) in message and "3 tries" in message and "'kitchen'" in message and "lots" in message


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.mark.parametrize("kind", ["openai", "ollama"])
def test_unreachable_server(kind: str) -> None:
    url = f"http://127.0.0.1:{_free_port()}"
    with pytest.raises(BeliefSceneError, match="cannot reach") as info:
        _provider(kind, url).score("bathroom", CLASSES)
    assert url in str(info.value)


def test_parse_answer_repairs_and_rejects() -> None:
    assert parse_answer('{"probabilities": {"toilet": "0.5", "stove": 1.7}}', ["toilet", "stove"]) == [0.5, 0.017]
    with pytest.raises(ValueError, match="missing"):
        parse_answer('{"toilet": 0.5}', ["toilet", "stove"])
    with pytest.raises(ValueError, match="no JSON"):
        parse_answer("toilet: yes", ["toilet"])
    with pytest.raises(ValueError, match="not a probability"):
        parse_answer('{"toilet": -1}', ["toilet"])
