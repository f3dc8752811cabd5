"""``scaractl serve``: the online interpolator behind a WebSocket (docs/protocol.md).

One :class:`~scaractl.online.session.OnlineSession` per server (the arm is one); every client may
send requests and subscribe to the stream. Requests are JSON objects with an ``op``; every
request but a right ``ack`` gets a reply (``{"type": "reply", "id", "op", "ok": true, ...}``
or ``... "ok": false, "error": {...}}``) and the server keeps running whatever a client
sends. Samples go to subscribers as ``{"type": "samples", "columns": [...], "rows": [...]}``.

Planning runs in a worker process (:mod:`scaractl.online.worker`), one request at a time; the
event loop only proposes and commits (cheap), so it answers other clients meanwhile. In the
default pacing the stream waits for a request being planned (its rows are not tied to wall
time); in real time it goes on and the request acts when its plan is ready.

Pacing: with ``realtime`` one row per cycle of wall time (lateness measured, in ``state``);
otherwise as fast as the fastest subscriber reads (a subscriber with a ``window`` holds the
stream to its acks). Each subscriber has its own bounded queue: one that falls
:data:`QUEUE` messages behind, or holds the stream for :data:`STALL_S` without an ack, is
dropped (close code 1013); the others go on. If the stream fails anyway, the failure is
logged, every client is told (``{"type": "fault"}``) and the arm is held where it stands.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import hmac
import ipaddress
import json
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed

from scaractl.errors import ProgramError, ScaraError
from scaractl.kinematics.robot import Robot
from scaractl.lang import units as u
from scaractl.online import worker
from scaractl.online.session import (ATTEMPTS, FEED_PERCENT, OnlineSession, Proposal, RefusedProgram,
                                     gave_up, plan)
from scaractl.motion.sampler import COLUMNS, UNITS

log = logging.getLogger("scaractl.online.server")

#: Largest request accepted [bytes]; a larger one closes the connection (code 1009).
MAX_MESSAGE = 1 << 20
#: Rows per samples message.
BATCH = 100
#: Real time: rows computed ahead at a time (a request acts at most this many cycles later).
AHEAD = 10
#: Real time: the last part of each cycle waited out busily, not by the event loop [s].
SPIN = 0.0012
#: Samples messages waiting per subscriber; one that falls this far behind is dropped.
QUEUE = 64
#: The default pacing makes rows while the fastest subscriber has fewer than this waiting.
LOW = 4
#: A subscriber with a window that holds the stream this long without an ack is dropped [s].
STALL_S = 5.0
#: Requests that plan (one at a time, in the worker process).
PLANNED = ("append", "feed", "pause", "resume", "abort", "input")
OPS = ("hello", *PLANNED, "state", "subscribe", "unsubscribe", "ack")
#: Close code for a subscriber dropped for being slow ("try again later").
TOO_SLOW = 1013


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class BadRequest(ScaraError):
    """A request that is wrong in itself (its fields), answered with this message."""


@dataclass(eq=False)
class _Client:
    conn: ServerConnection
    authorized: bool
    queue: collections.deque | None = None   # samples messages not yet sent, while subscribed
    sender: asyncio.Task | None = None
    ready: asyncio.Event = field(default_factory=asyncio.Event)   # the queue has a message
    window: int | None = None                # messages it may hold unacknowledged
    unacked: int = 0
    held_since: float | None = None          # since when its window holds the stream [s]


@dataclass
class Jitter:
    """How late each real-time cycle was sent [s]."""

    count: int = 0
    worst: float = 0.0
    total: float = 0.0

    def add(self, late: float) -> None:
        self.count += 1
        self.worst = max(self.worst, late)
        self.total += late

    def as_json(self) -> dict:
        return {"cycles": self.count, "max_ms": 1e3 * self.worst,
                "mean_ms": 1e3 * self.total / self.count if self.count else 0.0}


@dataclass
class Server:
    session: OnlineSession
    realtime: bool = False
    token: str | None = None
    clients: set = field(default_factory=set)
    jitter: Jitter = field(default_factory=Jitter)
    stopping: bool = False
    wake: asyncio.Event = field(default_factory=asyncio.Event)    # a request changed the queue
    room: asyncio.Event = field(default_factory=asyncio.Event)    # a subscriber has room
    busy: asyncio.Lock = field(default_factory=asyncio.Lock)      # a request is being planned
    faults: int = 0
    incidents: int = 0
    _tasks: set = field(default_factory=set)     # closes and notices under way

    def __post_init__(self) -> None:
        self.session.deltas = True      # plans cross from the worker process: changes only

    # -- connections ----------------------------------------------------------------------
    async def handler(self, conn: ServerConnection) -> None:
        client = _Client(conn, authorized=self.token is None)
        self.clients.add(client)
        try:
            async for message in conn:
                reply = await self.request(client, message)
                if reply is None:
                    continue
                close = reply.pop("close", False)
                await conn.send(_dumps(reply))
                if close:
                    await conn.close(1008, "bad token")
                    break
        except ConnectionClosed:
            pass
        finally:
            self._unsubscribe(client)
            self.clients.discard(client)

    async def request(self, client: _Client, message) -> dict | None:
        """One request -> its reply (None: a right ``ack``). Never raises for what a client
        sends; an error of the server's own is logged and answered without its details."""
        data = _loads(message)
        if isinstance(data, str):
            return _error(None, None, data)
        rid, op = data.get("id"), data.get("op")
        if op not in OPS:
            return _error(rid, None, f"unknown op {_short(op)}; expected one of {', '.join(OPS)}")
        try:
            if op == "hello":
                given = data.get("token", "")
                if self.token is not None and not (
                        isinstance(given, str) and hmac.compare_digest(_bytes(given), _bytes(self.token))):
                    return _error(rid, op, "bad token", close=True)
                client.authorized = True
                return self._reply(rid, op, columns=list(COLUMNS), units=[UNITS[c] for c in COLUMNS],
                                   cycle_s=self.session.cycle, realtime=self.realtime,
                                   state=self.state())
            if not client.authorized:
                return _error(rid, op, "send {\"op\": \"hello\", \"token\": ...} first", close=True)
            if op in PLANNED:
                result = await self._planned(op, _arguments(op, data))
                self.wake.set()
                return self._reply(rid, op, **result, state=self.state())
            result = self._at_once(client, op, data)
            return None if result is None else self._reply(rid, op, **result)
        except ProgramError as error:      # RefusedProgram: the first ones, and their count
            count = error.count if isinstance(error, RefusedProgram) else len(error.diagnostics)
            return _error(rid, op, "the program is wrong", diagnostics=[
                {"line": d.span.line if d.span else None,
                 "column": d.span.column if d.span else None,
                 "message": d.message, "hint": d.hint} for d in error.diagnostics],
                diagnostic_count=count, text=str(error))
        except ScaraError as error:
            return _error(rid, op, str(error))
        except Exception:  # noqa: BLE001 - a bug must not cost the client its link
            self.incidents += 1
            log.exception("internal error #%d answering %s", self.incidents, op)
            return _error(rid, op, f"internal error #{self.incidents} of the server (logged "
                                   "there); the request may not have been applied: see state")

    async def _planned(self, op: str, args: dict) -> dict:
        """A request that plans: proposed and committed here, planned in the worker process
        (one at a time; in the default pacing the stream waits for it)."""
        s = self.session
        async with self.busy:
            lead = self._lead_rows()
            step = s.propose(op, lead, **args)
            for _ in range(ATTEMPTS):
                if not isinstance(step, Proposal):
                    break
                planned = await worker.run(plan, step.job, s.robot)
                lead = self._lead_rows(planned.seconds)
                step = s.commit(step, planned, lead)
            return gave_up(step)

    def _lead_rows(self, seconds: float | None = None) -> int:
        """Real time: how many rows after the next one a request acts (twice the time its
        plan takes, and the rows computed ahead); the default pacing waits for the plan: 0."""
        if not self.realtime:
            return 0
        seconds = self.session.plan_s if seconds is None else seconds
        return math.ceil(2.0 * seconds / self.session.cycle) + AHEAD

    def _at_once(self, client: _Client, op: str, data: dict) -> dict | None:
        if op == "subscribe":
            window = data.get("window")
            if window is not None and (not isinstance(window, int) or isinstance(window, bool)
                                       or window < 1):
                raise BadRequest(f"subscribe: \"window\" must be a whole number >= 1, got "
                                 f"{_short(window)}")
            if client.queue is None:
                client.queue, client.window, client.unacked = collections.deque(), window, 0
                client.sender = asyncio.create_task(self._send_loop(client))
                self.room.set()
        elif op == "ack":
            count = data.get("count", 1)
            if not isinstance(count, int) or isinstance(count, bool) or count < 1:
                raise BadRequest(f"ack: \"count\" must be a whole number >= 1, got {_short(count)}")
            client.unacked = max(0, client.unacked - count)
            self.room.set()
            return None
        elif op == "unsubscribe":
            self._unsubscribe(client)
        return {"state": self.state()}

    def state(self) -> dict:
        state = self.session.state()
        if self.realtime:
            state["jitter"] = self.jitter.as_json()
        state["faults"] = self.faults
        return state

    def _reply(self, rid, op: str, **result) -> dict:
        return {"type": "reply", "id": rid, "op": op, "ok": True, **result}

    def _unsubscribe(self, client: _Client) -> None:
        if client.sender is not None:
            client.sender.cancel()
        client.queue = client.sender = client.window = None
        self.room.set()                        # a stream waiting on it goes on

    def _drop(self, client: _Client, reason: str) -> None:
        """A subscriber too slow for the stream: unsubscribed and closed (code 1013)."""
        self._unsubscribe(client)
        log.warning("dropped a subscriber: %s", reason)
        self._spawn(client.conn.close(TOO_SLOW, reason[:120]))

    def _spawn(self, coro) -> None:
        async def quietly():
            with contextlib.suppress(Exception):
                await coro
        task = asyncio.create_task(quietly())
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _send_loop(self, client: _Client) -> None:
        queue = client.queue
        with contextlib.suppress(ConnectionClosed, asyncio.CancelledError):
            while True:
                while not queue:
                    client.ready.clear()
                    await client.ready.wait()
                await client.conn.send(queue.popleft())
                self.room.set()

    # -- the stream -----------------------------------------------------------------------
    def subscribers(self) -> list[_Client]:
        return [c for c in self.clients if c.queue is not None]

    def _has_room(self) -> bool:
        """Default pacing: whether to make the next rows. Every subscriber with a window has
        one free (one that has held rows to come for STALL_S is dropped; while the arm stands
        nothing is held) and the fastest has fewer than LOW messages waiting."""
        subs = self.subscribers()
        now = time.monotonic()
        held = False
        rows_to_come = self.session.moving or self.session.phase == "aborting"
        for c in subs:
            if c.window is not None and c.unacked >= c.window and rows_to_come:
                c.held_since = c.held_since or now
                if now - c.held_since > STALL_S:
                    self._drop(c, f"no ack for {STALL_S:g} s with a window of {c.window}")
                else:
                    held = True
            else:
                c.held_since = None
        subs = self.subscribers()
        return bool(subs) and not held and min(len(c.queue) for c in subs) < LOW

    def publish(self, chunk) -> None:
        """One samples message to every subscriber's queue; one whose queue is full (it has
        fallen QUEUE messages behind) is dropped instead."""
        names = list(chunk.columns)          # the contract's, then do1, do2 ... once used
        message = json.dumps({"type": "samples", "columns": names,
                              "rows": np.column_stack([chunk.columns[c] for c in names]).tolist()})
        for client in self.subscribers():
            if len(client.queue) >= QUEUE:
                self._drop(client, f"fell {QUEUE} samples messages behind the stream")
                continue
            client.queue.append(message)
            client.unacked += 1
            client.ready.set()

    def tell_notices(self) -> None:
        """The session's notices (a WAIT DIN's timeout) as an error event to every client."""
        while self.session.notices:
            self.notify({"type": "error", "message": self.session.notices.pop(0),
                         "state": self.state()})

    def notify(self, message: dict) -> None:
        """A message to every client, whoever is subscribed (a fault)."""
        text = _dumps(message)
        for client in list(self.clients):
            if client.authorized:
                self._spawn(client.conn.send(text))

    def fault(self) -> None:
        """The stream failed: logged, every client told, the arm held where it stands."""
        self.faults += 1
        log.exception("the stream failed (fault #%d): the queue is dropped, the arm held", self.faults)
        with contextlib.suppress(Exception):
            self.session.halt()
        with contextlib.suppress(Exception):
            self.notify({"type": "fault", "message": (
                f"the stream failed (fault #{self.faults}, logged on the server): the queue "
                "is dropped and the arm stands where the last row sent left it"),
                "state": self.state()})

    async def run_stream(self) -> None:
        """Rows to subscribers: paced by the cycle (real time) or by the readers. Whatever
        goes wrong in one step is a fault (:meth:`fault`); the stream goes on."""
        step = self._realtime_step() if self.realtime else self._paced_step()
        while True:
            try:
                done = await anext(step)
            except StopAsyncIteration:
                return
            except Exception:  # noqa: BLE001 - the stream must not die
                self.fault()
                step = self._realtime_step() if self.realtime else self._paced_step()
                await asyncio.sleep(self.session.cycle)
                continue
            if done:
                return

    async def _paced_step(self):
        while True:
            if not self._has_room():
                if self.stopping and not (self.session.moving and self.subscribers()):
                    yield True
                await _nap(self.room)
                yield False
                continue
            async with self.busy:                  # a request being planned acts first
                chunk = self.session.take(BATCH)
            self.tell_notices()
            if chunk is None:
                if self.stopping:
                    yield True
                await _nap(self.wake)
                yield False
                continue
            self.publish(chunk)
            yield False

    async def _realtime_step(self):
        cycle = self.session.cycle
        start = time.perf_counter()
        sent = 0
        ahead: collections.deque = collections.deque()
        while True:
            if not ahead:     # rows are computed AHEAD cycles at a time, sent one a cycle
                chunk = self.session.take(AHEAD) or self.session.hold(AHEAD)
                self.tell_notices()
                ahead.extend(chunk[k:k + 1] for k in range(len(chunk)))
            due = start + (sent + 1) * cycle
            # the event loop wakes up to a millisecond late: sleep to just before the
            # cycle, then wait out the rest (a fraction of a millisecond of busy wait)
            await asyncio.sleep(max(0.0, due - time.perf_counter() - SPIN))
            while time.perf_counter() < due:
                pass
            self.jitter.add(max(0.0, time.perf_counter() - due))
            sent += 1
            self.publish(ahead.popleft())
            yield self.stopping and not self.session.moving and not ahead


async def _nap(event: asyncio.Event) -> None:
    """Until ``event`` is set (again), or 50 ms."""
    event.clear()
    with contextlib.suppress(asyncio.TimeoutError):
        await asyncio.wait_for(event.wait(), 0.05)


def _loads(message) -> dict | str:
    """A request's JSON object, or what is wrong with it (a message for the client)."""
    if isinstance(message, bytes):
        return "a request is a text message (JSON), not binary"
    try:
        data = json.loads(message, parse_constant=_no_constant, parse_float=_finite)
    except RecursionError:
        return "not JSON that can be read: nested too deep"
    except (ValueError, TypeError) as error:
        return f"not JSON: {error}"
    if not isinstance(data, dict):
        return "a request is a JSON object with an \"op\""
    return data


def _no_constant(name: str):
    raise ValueError(f"{name} is not JSON (numbers are finite)")


def _finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"the number {text[:40]} is out of range")
    return value


def _arguments(op: str, data: dict) -> dict:
    """A planned request's arguments, checked: value, name and what is allowed."""
    if op == "append":
        text = data.get("text")
        if not isinstance(text, str):
            raise BadRequest("append needs \"text\": one statement or a whole program")
        return {"text": text}
    if op == "feed":
        value, percent = data.get("value"), data.get("percent")
        if (value is None) == (percent is None):
            raise BadRequest("feed needs \"value\" [mm/s] or \"percent\" [%] (one of them)")
        name, number = ("value", value) if value is not None else ("percent", percent)
        # as the language checks SPEED and VJ=: a number of any size is answered, never
        # converted blindly (float() of a 400-digit int raises)
        if name == "value":
            wrong = u.SPEED.problem(number, "feed \"value\"", positive=True)
        else:
            wrong = FEED_PERCENT.problem(number, "feed \"percent\"", positive=True)
        if wrong:
            raise BadRequest(wrong)
        return {name: float(number)}
    if op == "input":
        number, state = data.get("input"), data.get("state")
        if not isinstance(number, int) or isinstance(number, bool) or number < 1:
            raise BadRequest(f"input needs \"input\": the input's number (1, 2, ...), got "
                             f"{_short(number)}")
        if isinstance(state, str):
            state = state.lower()
        if state not in ("on", "off", True, False):
            raise BadRequest(f"input needs \"state\": \"on\" or \"off\", got {_short(state)}")
        return {"input": number, "state": state in ("on", True)}
    return {}


def _short(value) -> str:
    """A client's value in a message, cut short."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _bytes(token: str) -> bytes:
    return token.encode("utf-8", "surrogatepass")


def _dumps(reply: dict) -> str:
    try:
        return json.dumps(reply, allow_nan=False)
    except (ValueError, TypeError):         # e.g. an id of the client's that JSON cannot hold
        return json.dumps({**reply, "id": None}, allow_nan=False, default=str)


def _error(rid, op: str | None, message: str, close: bool = False, **extra) -> dict:
    reply = {"type": "reply", "id": rid, "op": op, "ok": False, "error": {"message": message, **extra}}
    if close:
        reply["close"] = True
    return reply


async def serve_forever(robot: Robot, host: str = "127.0.0.1", port: int = 8765,
                        realtime: bool = False, token: str | None = None, cycle: float = 0.002,
                        ready=None, stop: asyncio.Event | None = None) -> Server:
    """Run the server until ``stop`` is set (or the task is cancelled); then bring the arm
    to a controlled stop in the stream and close. ``ready(port)`` is called once listening."""
    if not is_loopback(host) and not token:
        raise ScaraError(f"--host {host} is not loopback: give a --token that clients must send")
    server = Server(OnlineSession(robot, cycle), realtime, token)
    stop = stop or asyncio.Event()
    await asyncio.get_running_loop().run_in_executor(None, worker.pool)   # spawned, warm
    async with serve(server.handler, host, port, max_size=MAX_MESSAGE) as ws:
        if ready is not None:
            ready(ws.sockets[0].getsockname()[1])
        stream = asyncio.create_task(server.run_stream())
        try:
            await stop.wait()
        finally:
            server.stopping = True
            if server.session.phase == "moving":
                try:
                    await server._planned("pause", {})
                except Exception:  # noqa: BLE001 - no worker: the stop is planned here
                    log.exception("the worker could not plan the stop; planning it here")
                    with contextlib.suppress(Exception):
                        server.session.pause()
            server.wake.set()
            with contextlib.suppress(Exception):
                await asyncio.wait_for(stream, 10.0)
            stream.cancel()
    return server
