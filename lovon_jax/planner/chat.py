"""The chat planner: any OpenAI-compatible chat-completions server plans the task.

As in the paper, the language model gets a system prompt (its role, the answer
format, the objects the robot can detect), the task, and the feedback on every
sub-goal so far (done or failed), and answers with the next sub-instruction or
that the task is over. Each answer is validated: a JSON object
``{"instruction": "go to the chair at 0.5 m/s"}`` or ``{"done": true}``, an
instruction naming a known object and a sane speed. On any error (the server is
unreachable, times out, answers HTTP errors, non-JSON, a malformed message, an
unknown object, too many sub-goals) the planner switches for good to the
:class:`~lovon_jax.planner.rule.RulePlanner`, resumed after the sub-goals that
already succeeded, and says why in :attr:`ChatPlanner.fallback_reason`.

HTTP is the standard library's ``urllib``: no client package needed on the robot.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import urllib.error
import urllib.request
from typing import Any

from lovon_jax.planner.base import PlanError, SubGoal, find_speed, make_subgoal
from lovon_jax.planner.rule import RulePlanner, template_verbs
from lovon_jax.vocab import Vocabulary

SYSTEM_PROMPT = """\
You are the task planner of a legged robot that finds objects with its camera.
Split the user's task into sub-tasks and give them ONE AT A TIME, in order.
Each sub-task goes to exactly one object, with a speed in m/s, phrased like
"go to the chair at 0.50 m/s". When a sub-task failed you may retry it, skip it
or stop. The robot can detect only these objects: {objects}.
Answer with one JSON object and nothing else:
{{"instruction": "<the next sub-task>"}} or, when the task is finished, {{"done": true}}."""

_FENCE = re.compile(r"^```(?:json)?\s*|\s*```$")


class ChatPlannerError(RuntimeError):
    """The server could not be used or gave an invalid answer (the planner falls back)."""


@dataclasses.dataclass(frozen=True)
class ChatPlannerConfig:
    """Where the chat server is and how long to wait.

    Attributes:
        base_url: The API root, e.g. ``http://127.0.0.1:8000/v1`` (the request goes
            to ``{base_url}/chat/completions``).
        model: The model name the server expects.
        api_key: Sent as ``Authorization: Bearer``; empty for local servers.
        timeout_s: Seconds to wait for one answer.
        max_subgoals: Answers allowed per task (retries included) before falling back.
    """

    base_url: str
    model: str = "gpt-4o-mini"
    api_key: str = ""
    timeout_s: float = 10.0
    max_subgoals: int = 16

    @classmethod
    def from_env(
        cls,
        base_url: str | None = None,
        model: str | None = None,
        api_key: str | None = None,
        timeout_s: float | None = None,
    ) -> ChatPlannerConfig:
        """Flags first, then ``LOVON_PLANNER_URL|MODEL|KEY``, then ``OPENAI_BASE_URL``,
        ``OPENAI_MODEL`` and ``OPENAI_API_KEY``.

        Raises:
            ValueError: No base URL anywhere.
        """
        env = os.environ.get
        url = base_url or env("LOVON_PLANNER_URL") or env("OPENAI_BASE_URL")
        if not url:
            raise ValueError(
                "the chat planner needs a server: pass --planner-url URL or set "
                "LOVON_PLANNER_URL (or OPENAI_BASE_URL)"
            )
        return cls(
            base_url=url.rstrip("/"),
            model=model or env("LOVON_PLANNER_MODEL") or env("OPENAI_MODEL") or cls.model,
            api_key=api_key or env("LOVON_PLANNER_KEY") or env("OPENAI_API_KEY") or "",
            timeout_s=timeout_s if timeout_s is not None else cls.timeout_s,
        )


def chat_completion(config: ChatPlannerConfig, messages: list[dict[str, str]]) -> str:
    """One chat-completions request; returns the first choice's message content.

    Raises:
        ChatPlannerError: Unreachable, timed out, an HTTP error, or a body that is
            not a chat-completions answer.
    """
    body = json.dumps({"model": config.model, "messages": messages, "temperature": 0})
    headers = {"Content-Type": "application/json"}
    if config.api_key:
        headers["Authorization"] = f"Bearer {config.api_key}"
    request = urllib.request.Request(
        f"{config.base_url}/chat/completions", body.encode(), headers, method="POST"
    )
    try:
        with urllib.request.urlopen(request, timeout=config.timeout_s) as response:
            raw = response.read()
    except urllib.error.HTTPError as err:
        raise ChatPlannerError(f"the server answered HTTP {err.code} {err.reason}") from err
    except (urllib.error.URLError, TimeoutError, OSError) as err:
        raise ChatPlannerError(f"cannot reach {config.base_url} ({err})") from err
    try:
        content = json.loads(raw)["choices"][0]["message"]["content"]
    except (ValueError, KeyError, IndexError, TypeError) as err:
        raise ChatPlannerError(f"not a chat-completions answer: {raw[:200]!r}") from err
    if not isinstance(content, str):
        raise ChatPlannerError(f"the message content is not text: {content!r}")
    return content


def parse_answer(content: str) -> dict[str, Any]:
    """The JSON object in a model's answer (code fences allowed).

    Raises:
        ChatPlannerError: No JSON object, or neither a string ``instruction`` nor
            ``done: true``.
    """
    stripped = _FENCE.sub("", content.strip())
    start, end = stripped.find("{"), stripped.rfind("}")
    try:
        answer = json.loads(stripped[start : end + 1]) if 0 <= start < end else None
    except json.JSONDecodeError:
        answer = None
    if not isinstance(answer, dict):
        raise ChatPlannerError(f"the answer holds no JSON object: {content[:200]!r}")
    if answer.get("done") is True:
        return {"done": True}
    instruction = answer.get("instruction")
    if not isinstance(instruction, str) or not instruction.strip() or len(instruction) > 300:
        raise ChatPlannerError(f"the answer has no usable instruction: {content[:200]!r}")
    return {"done": False, "instruction": instruction}


class ChatPlanner:
    """Plans with a chat server, falling back to the rule planner (module notes).

    Attributes:
        name: ``chat``, or ``chat->rule`` once it has fallen back.
        fallback_reason: Why it fell back, or None.
        history: (instruction, succeeded or None while running) per sub-goal.
    """

    def __init__(self, vocab: Vocabulary, config: ChatPlannerConfig):
        self.vocab = vocab
        self.config = config
        self.verbs = template_verbs(vocab)
        self.name = "chat"
        self.fallback_reason: str | None = None
        self.history: list[tuple[SubGoal, bool | None]] = []
        self._task = ""
        self._rule: RulePlanner | None = None

    def _messages(self) -> list[dict[str, str]]:
        objects = ", ".join(self.vocab.class_names)
        lines = [f"Task: {self._task}"]
        for i, (goal, ok) in enumerate(self.history, 1):
            lines.append(f"Sub-task {i}: {goal.instruction!r}: {'done' if ok else 'failed'}")
        lines.append("What is the next sub-task?" if self.history else "What is the first sub-task?")
        return [
            {"role": "system", "content": SYSTEM_PROMPT.format(objects=objects)},
            {"role": "user", "content": "\n".join(lines)},
        ]

    def _ask(self) -> SubGoal | None:
        if len(self.history) >= self.config.max_subgoals:
            raise ChatPlannerError(f"more than {self.config.max_subgoals} sub-goals for one task")
        answer = parse_answer(chat_completion(self.config, self._messages()))
        if answer["done"]:
            return None
        speed = next((g.speed for g, _ in reversed(self.history)), None)
        speed = find_speed(self._task) if speed is None else speed
        try:
            return make_subgoal(answer["instruction"], self.vocab.classes, speed, self.verbs)
        except PlanError as err:
            raise ChatPlannerError(f"invalid instruction from the server: {err}") from err

    def _fall_back(self, reason: str) -> SubGoal | None:
        self.name, self.fallback_reason = "chat->rule", reason
        self._rule = RulePlanner(self.vocab)
        self._rule.start(self._task)  # PlanError here: the task itself is bad
        done = sum(1 for _, ok in self.history if ok)
        return self._rule.skip_to(done)

    def _next(self) -> SubGoal | None:
        try:
            goal = self._ask()
        except ChatPlannerError as err:
            return self._fall_back(str(err))
        if goal is not None:
            self.history.append((goal, None))
        return goal

    def start(self, task: str) -> SubGoal:
        """Asks for the first sub-goal (a task naming no class phrase may still work:
        the server may map "something to drink" to a cup).

        Raises:
            PlanError: An empty task, or the server fails and the rule planner
                finds no object in the task.
        """
        if not task or not task.strip():
            raise PlanError("the task is empty: say what to find, e.g. 'go to the chair at 0.5 m/s'")
        self._task, self.history, self._rule = task.strip(), [], None
        self.name, self.fallback_reason = "chat", None
        goal = self._next()
        if goal is None:
            return self._fall_back("the server said the task is done before any sub-goal")
        return goal

    def report(self, success: bool) -> SubGoal | None:
        if self._rule is not None:
            return self._rule.report(success)
        if not self.history:
            raise PlanError("report() before start()")
        self.history[-1] = (self.history[-1][0], success)
        return self._next()
