"""Start-up handshake and pairing of the agb loop nodes (needs rclpy).

Every node of a run (plant, controller, valve node, run-up, recorder) owns a
:class:`LoopLink`. The plant draws the run's *session* id when it starts;
every node draws its own *sender* id. Both travel in the ``tag``
(agb_msgs/LoopTag) that closes every agb message.

Handshake (topic ``loop_peers``, agb_msgs/LoopPeer, transient-local so the
order of start does not matter):

1. each node announces its role and node name, ``waiting``;
2. a node that is not the plant joins the session of the first plant it
   hears, and pairs with the first peer of its *upstream* role in that
   session (controller <- plant, valve <- controller, plant <- valve, or
   <- controller when the valves run inside the plant; run-up and recorder
   <- plant);
3. it announces ``ready`` once it knows its upstream peer and every writer
   it feeds the loop with *reaches* the peers that read it: each announced
   peer with a reader on that topic is in the ROS graph and the writer has
   matched at least as many readers as the graph shows (matching is what
   makes a reliable writer deliver; a sample written before it would be
   lost to that reader);
4. the plant publishes the measurement of step 0 only when its loop (and
   every role in its ``wait_for``) is ready, so no sample of the run is
   lost to a late start and none is sent twice.

From then on a node accepts loop messages only from its paired upstream
peer in its session (:meth:`LoopLink.accepts`); anything else is dropped and
counted (``foreign``), with a rate-limited warning. A paired peer that stays
silent for ``repair_after`` seconds (killed) may be replaced by a new peer
of the same role (restarted).

Authentication (loop_auth.py): with a per-run key (ROS parameter
``loop_key_file``, else the environment variable ``AGB_LOOP_KEY_FILE``; a
file of mode 0600, ``agb key new``; ``agb runup`` makes one per run) every
message a node sends is signed (:meth:`LoopLink.publish`: ``tag.mac``) and
every message it takes, ``loop_peers`` included, must carry a valid MAC over
its topic, ids and payload and be newer than the last one of its sender on
that topic; others are dropped and counted in ``foreign`` like unpaired ones
(:attr:`LoopLink.rejected_by` says why). Without a key the loop is
*unauthenticated*: pairing by the tags alone (which anyone in the domain can
read and copy); the node says so once at start.
"""
from __future__ import annotations

import os
import secrets
import time
from dataclasses import dataclass

from agb_common.loop_auth import KeyError_, LoopAuth, ReplayGuard, order_of, read_key
from agb_common.loop_codec import TAG as _TAG
from agb_common.params import ParamError
from agb_common.qos import STATE_PUB, STATE_SUB
from agb_common.ros_common import check_enum, enum_values
from agb_msgs.msg import LoopPeer, LoopTag

#: environment variable naming the loop key file when the node has no ``loop_key_file`` parameter
KEY_ENV = "AGB_LOOP_KEY_FILE"

__all__ = ["CallGuard", "LoopLink", "Peer", "new_id", "ROLES", "KEY_ENV", "load_loop_key"]

ROLES = ("plant", "controller", "valve", "runup", "recorder")
_ROLES, _STATES = enum_values(LoopPeer, "ROLE"), enum_values(LoopPeer, "STATE")
#: with the plant running, how long a node trusts that its outputs reach their readers [s]
READY_RECHECK = 1.0


def new_id() -> int:
    """A random non-zero 64-bit id (sender or session)."""
    return secrets.randbits(64) or 1


@dataclass
class Peer:
    role: str
    node: str
    state: str
    sender: int
    session: int
    upstream: int
    waiting: str
    seen: float


def load_loop_key(node) -> tuple[bytes | None, str]:
    """The node's loop key and where it came from: ROS parameter
    ``loop_key_file`` (declared here if needed), else ``$AGB_LOOP_KEY_FILE``;
    (None, "") without either. A bad file is a ParamError (one line)."""
    if not node.has_parameter("loop_key_file"):
        from rcl_interfaces.msg import ParameterDescriptor
        node.declare_parameter("loop_key_file", "", ParameterDescriptor(
            description="[-] file with the run's loop key (hex, mode 0600); empty: $AGB_LOOP_KEY_FILE, "
                        "else the loop is unauthenticated", read_only=True))
    path = node.get_parameter("loop_key_file").value or ""
    src = "parameter loop_key_file"
    if not path:
        path, src = os.environ.get(KEY_ENV, ""), KEY_ENV
    if not path:
        return None, ""
    try:
        return read_key(path), f"{src} ({path})"
    except KeyError_ as exc:
        raise ParamError(f"node {node.get_fully_qualified_name()}", src, str(exc)) from None


def _fqn(ns: str, name: str) -> str:
    return f"{ns.rstrip('/')}/{name}"


class LoopLink:
    """One node's side of the handshake and of the pairing.

    ``upstream_role`` is the role whose messages this node takes as loop
    input (None for observers); ``outputs`` lists ``(publisher, need)``:
    the writers whose readers must be reached before the node is ready,
    ``need`` the roles of which one must be among those readers. The plant
    passes its own ``session``.
    """

    def __init__(self, node, role: str, upstream_role: str | None, outputs=(),
                 session: int = 0, repair_after: float = 2.0):
        role = check_enum(LoopPeer, "ROLE", role, "loop role")      # = ROLES (tests/test_msg_enums.py)
        key, source = load_loop_key(node)
        self.auth = LoopAuth(key) if key is not None else None
        self.guard = ReplayGuard()
        self.rejected_by = {"pairing": 0, "signature": 0, "replay": 0}
        self._topics: dict[str, str] = {}
        self._pub_topics: dict = {}
        if self.auth is not None:
            node.get_logger().info(f"loop authenticated: key from {source}")
        else:
            node.get_logger().info("loop UNAUTHENTICATED (no loop_key_file / $AGB_LOOP_KEY_FILE): "
                                   "peers are told apart by their tags only, which any node in the "
                                   "domain can copy (README threat model)")
        self.node, self.role, self.upstream_role = node, role, upstream_role
        self.sender = new_id()
        self.session = session
        self.owner = session != 0          # the plant owns its session
        self.outputs = list(outputs)
        self.repair_after = repair_after
        self.upstream = 0
        self.peers: dict[int, Peer] = {}
        self.foreign = 0                   # messages dropped as not from the paired peer
        self.state, self.waiting = "waiting", "session" if not self.owner else ""
        self.last_accept = time.monotonic()
        self.fqn = node.get_fully_qualified_name()
        self._announced = None
        self._ready_until = 0.0            # outputs_ready: a positive answer kept until then
        self._warned: set[int] = set()
        self.tag = LoopTag(sender=self.sender, session=self.session)
        self._pub = node.create_publisher(LoopPeer, "loop_peers", STATE_PUB)
        node.create_subscription(LoopPeer, "loop_peers", self._on_peer, STATE_SUB)
        self.announce()

    # -- handshake ----------------------------------------------------------
    def announce(self, state: str | None = None, waiting: str | None = None) -> None:
        """Publish this node's LoopPeer if anything changed."""
        if state is not None:
            self.state = check_enum(LoopPeer, "STATE", state, "loop state")
        if waiting is not None:
            self.waiting = waiting
        key = (self.state, self.session, self.upstream, self.waiting)
        if key == self._announced:
            return
        self._announced = key
        msg = LoopPeer(role=self.role, node=self.fqn, state=self.state, upstream=self.upstream,
                       waiting=self.waiting)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.tag = LoopTag(sender=self.sender, session=self.session)
        self.publish(self._pub, msg)

    def _on_peer(self, msg: LoopPeer) -> None:
        t = msg.tag
        if t.sender == self.sender:
            return
        if self.auth is not None and not self.verify(msg, "loop_peers"):
            return
        if msg.role not in _ROLES or msg.state not in _STATES:     # LoopPeer's ROLE_* / STATE_* constants
            if t.sender not in self._warned:
                self._warned.add(t.sender)
                self.node.get_logger().warning(
                    f"loop_peers from {msg.node!r}: role {msg.role!r} / state {msg.state!r} not among "
                    f"LoopPeer's ROLE_* ({', '.join(_ROLES)}) / STATE_* ({', '.join(_STATES)}): ignored")
            return
        now = time.monotonic()
        self.peers[t.sender] = Peer(msg.role, msg.node, msg.state, t.sender, t.session, msg.upstream,
                                    msg.waiting, now)
        if msg.role == "plant" and t.session != self.session and not self.owner:
            if self.session == 0 or self._upstream_silent(now):
                self._join(t.session)
            elif t.sender not in self._warned:
                self._warned.add(t.sender)
                self.node.get_logger().warning(
                    f"another plant ({msg.node}, session {t.session:016x}) shares this namespace; "
                    f"staying with session {self.session:016x}: its messages are dropped and counted")
        if self.session and self.upstream_role and msg.role == self.upstream_role \
                and t.session == self.session and t.sender != self.upstream:
            if self.upstream == 0 or (self._upstream_silent(now) and msg.state != "done"):
                old = self.upstream
                self.upstream = t.sender
                self.last_accept = now
                if old:
                    self.node.get_logger().warning(
                        f"paired {self.upstream_role} silent for {self.repair_after} s: "
                        f"pairing with {msg.node} instead")
                self.on_paired(self.peers[t.sender])

    def _upstream_silent(self, now: float) -> bool:
        return now - self.last_accept > self.repair_after

    def _join(self, session: int) -> None:
        old = self.session
        self.session = session
        self._ready_until = 0.0
        self.tag = LoopTag(sender=self.sender, session=session)
        self.upstream = 0
        self.last_accept = time.monotonic()
        if self.upstream_role == "plant":
            plant = [p for p in self.peers.values() if p.role == "plant" and p.session == session]
            if plant:
                self.upstream = plant[-1].sender
        self.on_session(old, session)
        self.announce()

    def on_session(self, old: int, new: int) -> None:
        """Called when the node joins a (new) session; nodes override it to reset."""

    def on_paired(self, peer: Peer) -> None:
        """Called when the node pairs with an upstream peer."""

    def peers_in_session(self, role: str | None = None) -> list[Peer]:
        return [p for p in self.peers.values()
                if p.session == self.session and self.session and (role is None or p.role == role)]

    def peer(self, sender: int) -> Peer | None:
        return self.peers.get(sender)

    def reaches(self, publisher, need: tuple[str, ...] = ()) -> str:
        """'' when ``publisher`` has matched the readers of every announced
        peer of this session that reads its topic, and at least one of them
        has a role in ``need`` (if given); else what is still missing."""
        topic = publisher.topic_name
        infos = self.node.get_subscriptions_info_by_topic(topic)
        readers = {_fqn(i.node_namespace, i.node_name) for i in infos}
        reading = [p for p in self.peers_in_session() if p.node in readers]
        if need and not any(p.role in need for p in reading):
            return f"a {' or '.join(need)} reading {topic}"
        if reading and publisher.get_subscription_count() < len(infos):
            return f"{topic} matching ({publisher.get_subscription_count()} of {len(infos)} readers)"
        return ""

    def outputs_ready(self) -> str:
        """'' when every (publisher, need) in ``self.outputs`` reaches its readers.
        Once the session's plant is running (its start gate, which needs every output
        reached, has passed), a positive answer is kept for ``READY_RECHECK`` s instead
        of asking the ROS graph on every handshake tick (each ask is a graph query of
        a few hundred us that the nodes' timers made 20 times a second during the run)."""
        now = time.monotonic()
        if now < self._ready_until:
            return ""
        for pub, need in self.outputs:
            w = self.reaches(pub, need)
            if w:
                self._ready_until = 0.0
                return w
        if any(p.role == "plant" and p.state == "running" for p in self.peers_in_session()) \
                or (self.owner and self.state == "running"):
            self._ready_until = now + READY_RECHECK
        return ""

    # -- authentication ---------------------------------------------------------
    @property
    def authenticated(self) -> bool:
        return self.auth is not None

    def topic(self, name: str) -> str:
        """``name`` resolved in the node's namespace (remappings applied), cached."""
        t = self._topics.get(name)
        if t is None:
            t = self._topics[name] = self.node.resolve_topic_name(name)
        return t

    def sign(self, msg, topic: str) -> None:
        """Set ``msg.tag.mac`` for ``topic`` (relative or resolved name) when keyed."""
        if self.auth is not None:
            self.auth.sign(self.topic(topic), msg)

    def publish(self, pub, msg) -> None:
        """Sign ``msg`` for ``pub``'s topic (when keyed) and publish it. Sign
        right before publishing: messages often share the node's tag object."""
        if self.auth is not None:
            t = self._pub_topics.get(pub)
            if t is None:                       # Publisher.topic_name asks rcl each time: cached
                t = self._pub_topics[pub] = pub.topic_name
            self.auth.sign(t, msg)
        pub.publish(msg)

    def verify(self, msg, topic: str) -> bool:
        """True without a key; with one, True for a message with a valid MAC
        for ``topic`` that is newer than the last of its sender there. Else
        counted as foreign (signature or replay) and False."""
        if self.auth is None:
            return True
        t = self._topics.get(topic) or self.topic(topic)
        ok = self.auth.check(t, msg)          # fields read once: (sender, session, order, mac)
        if ok is None:
            tag = msg.tag
            self.reject(f"{t}: {'unsigned' if tag.mac == 0 else 'bad signature'}, sender {tag.sender:016x}",
                        "signature")
            return False
        if not self.guard.fresh(t, *ok):
            self.reject(f"{t}: replayed or out of order, sender {ok[0]:016x}", "replay")
            return False
        return True

    # -- pairing on the data path ---------------------------------------------
    def accepts(self, msg, topic: str | None = None) -> bool:
        """True for a message (or tag) of this session from the paired upstream
        peer, and with a key for a message of ``topic`` that :meth:`verify`
        accepts; otherwise it is counted in ``foreign`` (and a warning is
        logged, at most once a second). With a key, a bare tag or no topic is
        a programming error (TypeError): there is nothing to check the
        signature of, and silently dropping every message would hide it."""
        tag = getattr(msg, "tag", msg)
        if self.auth is not None and (topic is None or tag is msg):
            raise TypeError("LoopLink.accepts(msg, topic) needs the message and its topic in a keyed loop")
        if not (tag.session == self.session and tag.sender == self.upstream and self.session):
            self.reject(f"session {tag.session:016x}, sender {tag.sender:016x}")
            return False
        if self.auth is not None and not self.verify(msg, topic):
            return False
        self.last_accept = time.monotonic()
        return True

    def in_session(self, msg, sender: int, topic: str | None = None) -> bool:
        """True for a message (or tag) of this session from ``sender`` (e.g. the
        paired run-up node), with a key also verified (:meth:`verify`), else
        counted as foreign."""
        tag = getattr(msg, "tag", msg)
        if self.auth is not None and (topic is None or tag is msg):
            raise TypeError("LoopLink.in_session(msg, sender, topic) needs the message and its topic in a "
                            "keyed loop")
        if not (tag.session == self.session and tag.sender == sender and self.session and sender):
            self.reject(f"session {tag.session:016x}, sender {tag.sender:016x}")
            return False
        return self.auth is None or self.verify(msg, topic)

    # -- raw CDR on the data path (issue 10: agb_common/loop_codec.py) ---------------
    def cdr_input(self, topic: str, typename: str, sender=None, observe: bool = True):
        """The raw-bytes form of :meth:`accepts` (``sender`` None) or :meth:`in_session`
        (``sender()`` gives the sender id) for one topic of a fixed-layout loop type:
        a function ``accept(raw) -> bool`` for plain little-endian CDR bytes (the
        tag is read from their end; with a key the MAC and the replay order from the
        bytes, :meth:`LoopAuth.cdr_checker`). Same rules and counters as the object
        path; ``observe`` (the upstream's answer) refreshes ``last_accept`` as
        :meth:`accepts` does."""
        t = self.topic(topic)
        check = self.auth.cdr_checker(t, typename.rsplit("/", 1)[-1]) if self.auth is not None else None
        fresh, tag_unpack, clock = self.guard.fresh, _TAG.unpack_from, time.monotonic

        def accept(raw) -> bool:
            s, session, mac = tag_unpack(raw, len(raw) - 24)
            want = self.upstream if sender is None else sender()
            if not (session == self.session and s == want and session and want):
                self.reject(f"session {session:016x}, sender {s:016x}")
                return False
            if check is not None:
                ok = check(raw)
                if not ok:
                    self.reject(f"{t}: {'unsigned' if mac == 0 else 'bad signature'}, sender {s:016x}",
                                "signature")
                    return False
                if not fresh(t, *ok):
                    self.reject(f"{t}: replayed or out of order, sender {s:016x}", "replay")
                    return False
            if observe and sender is None:
                self.last_accept = clock()
            return True
        return accept

    def cdr_output(self, pub, typename: str):
        """A function ``send(raw)`` publishing plain little-endian CDR bytes of a
        fixed-layout loop type on ``pub``, signed first when keyed (the MAC from the
        bytes, :meth:`LoopAuth.cdr_signer`; the bytes' tag must be this node's)."""
        publish = pub.publish
        if self.auth is None:
            return publish
        sign = self.auth.cdr_signer(pub.topic_name, typename.rsplit("/", 1)[-1])

        def send(raw) -> None:
            publish(sign(raw))
        return send

    def reject(self, what: str, why: str = "pairing") -> None:
        self.foreign += 1
        self.rejected_by[why] = self.rejected_by.get(why, 0) + 1
        self.node.get_logger().warning(
            f"dropped a message from outside the loop ({what}; {self.foreign} so far)",
            throttle_duration_sec=1.0)


class CallGuard:
    """Who may call a node's services (and publish its ``impact``), and who may
    change its parameters at run time.

    * With a loop key: a request must carry a valid MAC for the resolved
      service name (:func:`agb_common.loop_auth.sign_request`: the caller
      holds the key), name the current session when the node follows one, and
      not have been seen before (a replayed request is refused). Runtime
      parameter changes from outside the process (``ros2 param set``) are
      refused: the keyed loop is driven through its signed services only.
    * Without a key: the request's tag must name the current session and a
      trusted sender: the paired run-up node (``trusted()``) or an id in the
      ROS parameter ``allowed_callers`` (hex); ``'*'`` there lets anyone call
      (the behaviour before issue 16; tags can be copied by anyone in the domain).

    ``check(req, name)`` returns '' when allowed, else the reason (counted in
    ``refused``, logged rate-limited).
    """

    def __init__(self, node, session=lambda: 0, trusted=lambda: (), key: bytes | None = None,
                 auth=None, guard=None):
        from rcl_interfaces.msg import ParameterDescriptor
        self.node = node
        self.session, self.trusted = session, trusted
        if auth is None:
            key = load_loop_key(node)[0] if key is None else key
            auth = LoopAuth(key) if key is not None else None
        self.auth, self.guard = auth, guard if guard is not None else ReplayGuard()
        if not node.has_parameter("allowed_callers"):
            node.declare_parameter("allowed_callers", [""], ParameterDescriptor(
                description="[-] without a loop key: sender ids (hex) allowed to call the services besides "
                            "the paired run-up node; '*' = anyone in the domain", read_only=True))
        allowed = [a.strip().lower() for a in node.get_parameter("allowed_callers").value if a.strip()]
        self.anyone = "*" in allowed
        try:
            self.allowed = {int(a, 16) for a in allowed if a != "*"}
        except ValueError:
            raise ParamError(f"node {node.get_fully_qualified_name()}", "parameter allowed_callers",
                             f"expected hex sender ids or '*', got {allowed}") from None
        self.refused = 0
        #: called after a refused runtime parameter change (the node may publish its status)
        self.on_refused = None
        self._internal = False
        if self.auth is not None:
            node.add_on_set_parameters_callback(self._on_set_parameters)

    def internal(self):
        """Context for the node's own parameter changes (e.g. set_mode)."""
        guard = self

        class _Ctx:
            def __enter__(self):
                guard._internal = True

            def __exit__(self, *exc):
                guard._internal = False
        return _Ctx()

    def _on_set_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult
        if self._internal:
            return SetParametersResult(successful=True)
        self.refused += 1
        if self.on_refused is not None:
            self.on_refused()
        return SetParametersResult(successful=False, reason=(
            "the loop is keyed (README threat model): its parameters are read-only while it runs; "
            "use its signed services"))

    def check(self, req, name: str) -> str:
        why = self._why(req, name)
        if why:
            self.refused += 1
            self.node.get_logger().warning(f"refused {name}: {why} ({self.refused} refused so far)",
                                           throttle_duration_sec=1.0)
        return why

    def _why(self, req, name: str) -> str:
        tag = req.tag
        session = self.session() or 0
        if self.auth is not None:
            service = self.node.resolve_service_name(name) if hasattr(self.node, "resolve_service_name") \
                else self.node.resolve_topic_name(name)
            if tag.mac == 0:
                return "unsigned request: this loop is keyed, only holders of its key may call it"
            if not self.auth.verify(service, req):
                return "bad signature: not signed with this run's key for this service"
            if session and tag.session != session:
                return f"request for session {tag.session:016x}, this run is {session:016x}"
            if not self.guard.fresh(service, tag.sender, tag.session, order_of(req), tag.mac):
                return "replayed request"
            return ""
        if self.anyone:
            return ""
        if session and tag.session != session:
            return (f"caller {tag.sender:016x} names session {tag.session:016x}, this run is {session:016x} "
                    "(unauthenticated loop: allowed are the paired run-up node and allowed_callers)")
        if tag.sender and (tag.sender in self.allowed or tag.sender in set(self.trusted())):
            return ""
        return (f"caller {tag.sender:016x} is neither the paired run-up node nor in allowed_callers "
                "(unauthenticated loop; README threat model)")
