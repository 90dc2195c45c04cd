"""The planners: the offline rule planner, and the chat planner against a real HTTP
server on loopback that speaks the chat-completions protocol (no mock objects: the
planner's urllib requests go through a socket to ``http.server``).

The claims: a long task splits into sub-instructions in the models' phrasing and
advances on success; an empty or nonsense task is a PlanError; the chat planner
sends the system prompt, the task and the feedback, and uses valid answers; an
unreachable server, a timeout, HTTP errors, a non-JSON body, a malformed message,
an unknown object or an endless plan all fall back to the rule planner, resumed
after the sub-goals already done.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from lovon_jax.planner import (
    ChatPlanner,
    ChatPlannerConfig,
    PlanError,
    RulePlanner,
    find_object,
    find_speed,
    split_task,
)
from lovon_jax.planner.chat import ChatPlannerError, parse_answer
from lovon_jax.vocab import load_vocabulary

VOCAB = load_vocabulary()
LONG_TASK = "go to the chair at 0.5 m/s, then find the person, and finally the backpack"


class ChatServer(ThreadingHTTPServer):
    """A local chat-completions server. Each request pops the next scripted reply:
    a string (the message content), ``("status", code)``, ``("raw", bytes)`` or
    ``("sleep", seconds, content)``. It records every request body and header."""

    def __init__(self, replies):
        super().__init__(("127.0.0.1", 0), _Handler)
        self.replies = list(replies)
        self.requests: list[dict] = []
        self.headers_seen: list[dict] = []

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}/v1"


class _Handler(BaseHTTPRequestHandler):
    def log_message(self, *args) -> None:  # keep pytest's output clean
        pass

    def do_POST(self) -> None:
        server: ChatServer = self.server  # type: ignore[assignment]
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        server.requests.append({"path": self.path, **body})
        server.headers_seen.append(dict(self.headers))
        reply = server.replies.pop(0) if server.replies else json.dumps({"done": True})
        if isinstance(reply, tuple) and reply[0] == "status":
            self.send_error(reply[1])
            return
        if isinstance(reply, tuple) and reply[0] == "sleep":
            time.sleep(reply[1])
            reply = reply[2]
        if isinstance(reply, tuple) and reply[0] == "raw":
            payload = reply[1]
        else:
            payload = json.dumps({
                "id": "chatcmpl-test", "object": "chat.completion", "model": body["model"],
                "choices": [{"index": 0, "finish_reason": "stop",
                             "message": {"role": "assistant", "content": reply}}],
            }).encode()  # fmt: skip
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(payload)))
        self.end_headers()
        self.wfile.write(payload)


@pytest.fixture
def chat_server():
    servers = []

    def start(replies):
        server = ChatServer(replies)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.shutdown()
        server.server_close()


def _instruction(text: str) -> str:
    return json.dumps({"instruction": text})


# --- rule planner ---------------------------------------------------------------


def test_rule_planner_splits_a_long_task_and_advances_on_success() -> None:
    planner = RulePlanner(VOCAB)
    first = planner.start(LONG_TASK)
    assert (first.instruction, first.class_name, first.speed) == (
        "go to the chair at 0.5 m/s", "chair", 0.5)  # fmt: skip
    second = planner.report(True)
    assert second.instruction == "find the person at 0.50 m/s"  # speed carried over
    third = planner.report(True)
    assert third.instruction == "go to the backpack at 0.50 m/s"  # verb supplied
    assert third.class_name == "backpack"
    assert planner.report(True) is None


@pytest.mark.parametrize(
    "task",
    [
        "the goal is the chair, travel at 0.5 m/s",
        "could you go to the chair at 0.5 m/s?",
        "with a speed of 0.5 m/s, walk to the chair",
        "your target is the chair. speed 0.5 m/s",
    ],
)
def test_rule_planner_keeps_a_phrasing_that_states_its_speed(task: str) -> None:
    # Held-out templates start with words that are no verb: kept word for word, so
    # the L2MM reads the user's phrasing, not the planner's rewrite of it.
    (goal,) = RulePlanner(VOCAB).make_plan(task)
    assert goal.instruction == task
    assert (goal.class_name, goal.speed) == ("chair", 0.5)


def test_rule_planner_stops_on_a_failed_subgoal() -> None:
    planner = RulePlanner(VOCAB)
    planner.start(LONG_TASK)
    assert planner.report(False) is None


def test_rule_planner_keeps_one_goal_phrasings_and_follow() -> None:
    # ", then walk over" names no object: it stays with its sub-goal.
    assert split_task("look for the chair, then walk over at 0.3 m/s", VOCAB.classes) == [
        "look for the chair, then walk over at 0.3 m/s"
    ]
    plan = RulePlanner(VOCAB).make_plan(
        "walk to the sofa at 0.4 m/s. After that find the person and follow them"
    )
    assert [g.class_name for g in plan] == ["couch", "person"]  # synonyms too
    assert [g.follow for g in plan] == [False, True]
    assert plan[1].speed == 0.4


@pytest.mark.parametrize("task", ["", "   ", "hello there", "do a barrel roll at 0.5 m/s"])
def test_empty_or_nonsense_task_is_a_plan_error(task: str) -> None:
    with pytest.raises(PlanError):
        RulePlanner(VOCAB).start(task)


def test_speed_and_object_reading() -> None:
    assert find_speed("go at .75 m/s") == 0.75
    assert find_speed("go to the cup") is None
    with pytest.raises(PlanError):
        find_speed("go to the cup at 9 m/s")
    assert find_object("the cell phone on the table", VOCAB.classes) == ("cell phone", "cell phone")
    assert find_object("nothing here", VOCAB.classes) is None


# --- chat planner against a real server -------------------------------------------


def test_chat_planner_sends_prompt_task_and_feedback(chat_server) -> None:
    server = chat_server([
        _instruction("go to the chair at 0.50 m/s"),
        "```json\n" + _instruction("approach the person") + "\n```",  # fences are fine
        _instruction("go to the person at 0.30 m/s"),  # a retry after the failure
        json.dumps({"done": True}),
    ])  # fmt: skip
    config = ChatPlannerConfig(server.url, model="test-model", api_key="sk-test", timeout_s=5)
    planner = ChatPlanner(VOCAB, config)
    assert planner.start("chair then person at 0.5 m/s").instruction == "go to the chair at 0.50 m/s"
    assert planner.report(True).instruction == "approach the person at 0.50 m/s"
    assert planner.report(False).speed == 0.3
    assert planner.report(True) is None
    assert planner.name == "chat" and planner.fallback_reason is None
    first, last = server.requests[0], server.requests[-1]
    assert first["path"] == "/v1/chat/completions" and first["model"] == "test-model"
    assert first["messages"][0]["role"] == "system"
    assert "chair" in first["messages"][0]["content"]  # the object list
    assert "Task: chair then person at 0.5 m/s" in first["messages"][1]["content"]
    feedback = last["messages"][1]["content"]
    assert "'go to the chair at 0.50 m/s': done" in feedback
    assert "'approach the person at 0.50 m/s': failed" in feedback
    assert server.headers_seen[0]["Authorization"] == "Bearer sk-test"


@pytest.mark.parametrize(
    "reply",
    [
        ("status", 500),
        ("status", 404),
        ("raw", b"<html>not json</html>"),
        ("raw", json.dumps({"choices": []}).encode()),
        "Sure! The next step is to go to the chair.",  # prose, no JSON
        json.dumps({"instruction": ""}),
        json.dumps({"instruction": "fly to the moon at 0.5 m/s"}),  # no known object
        json.dumps({"instruction": "go to the chair at 40 m/s"}),  # absurd speed
        json.dumps({"done": True}),  # done before anything
    ],
    ids=["http500", "http404", "html", "no-choices", "prose", "empty", "unknown-object",
         "bad-speed", "done-at-once"],  # fmt: skip
)
def test_chat_planner_falls_back_on_a_bad_first_answer(chat_server, reply) -> None:
    server = chat_server([reply])
    planner = ChatPlanner(VOCAB, ChatPlannerConfig(server.url, timeout_s=5))
    goal = planner.start(LONG_TASK)
    assert planner.name == "chat->rule" and planner.fallback_reason
    assert goal.instruction == "go to the chair at 0.5 m/s"  # the rule plan's first
    assert planner.report(True).class_name == "person"
    assert len(server.requests) == 1  # no more requests once fallen back


def test_chat_planner_falls_back_mid_task_after_the_done_subgoals(chat_server) -> None:
    server = chat_server([_instruction("go to the chair at 0.5 m/s"), ("status", 503)])
    planner = ChatPlanner(VOCAB, ChatPlannerConfig(server.url, timeout_s=5))
    planner.start(LONG_TASK)
    goal = planner.report(True)  # the server fails now: the rule plan resumes at #2
    assert planner.name == "chat->rule" and "503" in planner.fallback_reason
    assert goal.class_name == "person"


def test_chat_planner_unreachable_server_falls_back() -> None:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    planner = ChatPlanner(VOCAB, ChatPlannerConfig(f"http://127.0.0.1:{port}/v1", timeout_s=2))
    assert planner.start(LONG_TASK).class_name == "chair"
    assert "cannot reach" in planner.fallback_reason


def test_chat_planner_timeout_falls_back(chat_server) -> None:
    server = chat_server([("sleep", 2.0, _instruction("go to the cup at 0.5 m/s"))])
    planner = ChatPlanner(VOCAB, ChatPlannerConfig(server.url, timeout_s=0.3))
    assert planner.start(LONG_TASK).class_name == "chair"
    assert planner.name == "chat->rule"


def test_chat_planner_endless_plan_falls_back(chat_server) -> None:
    server = chat_server([_instruction("go to the chair at 0.5 m/s")] * 10)
    planner = ChatPlanner(VOCAB, ChatPlannerConfig(server.url, timeout_s=5, max_subgoals=3))
    planner.start("go to the chair at 0.5 m/s")
    planner.report(True)
    planner.report(True)
    assert planner.report(True) is None  # rule plan: its only sub-goal is done
    assert "more than 3" in planner.fallback_reason


def test_chat_planner_maps_a_task_without_class_words(chat_server) -> None:
    """The server may understand what the rule planner cannot."""
    server = chat_server([_instruction("go to the cup at 0.4 m/s")])
    planner = ChatPlanner(VOCAB, ChatPlannerConfig(server.url, timeout_s=5))
    assert planner.start("bring me something to drink from").class_name == "cup"
    assert planner.report(True) is None


def test_chat_planner_bad_task_with_failing_server_is_a_plan_error(chat_server) -> None:
    server = chat_server([("status", 500)])
    planner = ChatPlanner(VOCAB, ChatPlannerConfig(server.url, timeout_s=5))
    with pytest.raises(PlanError):
        planner.start("hello there")
    with pytest.raises(PlanError):
        planner.start("")


def test_chat_config_from_env(monkeypatch) -> None:
    for name in ("LOVON_PLANNER_URL", "OPENAI_BASE_URL", "LOVON_PLANNER_KEY", "OPENAI_API_KEY"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(ValueError):
        ChatPlannerConfig.from_env()
    monkeypatch.setenv("OPENAI_BASE_URL", "http://localhost:9/v1/")
    monkeypatch.setenv("OPENAI_API_KEY", "k")
    config = ChatPlannerConfig.from_env(model="m")
    assert (config.base_url, config.model, config.api_key) == ("http://localhost:9/v1", "m", "k")


def test_parse_answer() -> None:
    assert parse_answer('{"done": true}') == {"done": True}
    assert parse_answer('ok: {"instruction": "go to the cup"}')["instruction"] == "go to the cup"
    for bad in ("", "[]", '{"instruction": 3}', '{"done": "yes"}'):
        with pytest.raises(ChatPlannerError):
            parse_answer(bad)
