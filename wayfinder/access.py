"""Who may say what on a rig's bus: zenoh access control generated from the registry.

A connection's role is the common name of its certificate (`wayfinder certs`). A role may publish only the topics
it produces (the registry's producer column, and a topic's `also_published_by`), its own health and its own
liveliness token, and answer only its own queries; every role may subscribe, watch liveliness and ask queries.
The routers link to each other as role `router` and forward everything. Anything else is denied, silently: zenoh
drops the message at the router and the sender is not told.
"""

from __future__ import annotations

from collections.abc import Iterable

from wayfinder import registry
from wayfinder.registry import EVERY_SERVICE, Topic

ROUTER_ROLE = "router"
# Roles that are not services: the dashboard and the rig's own controls (user.command), and the tools
# (`wayfinder status`, the healthchecks), which only listen.
TOOL_ROLE = "tool"
ROLES = frozenset(
    {*registry.SERVICES, *registry.producers(), *(r for t in registry.TOPICS for r in t.also_published_by), TOOL_ROLE}
)

_ALL_MESSAGES = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
]


def publishers(t: Topic, stand_ins: bool = False) -> set[str]:
    """The roles that may publish topic `t` (for per-service topics: each its own key)."""
    if t.producer == EVERY_SERVICE:
        return set(ROLES - {TOOL_ROLE})
    roles = {t.producer, *t.also_published_by}
    if stand_ins:
        roles |= {sim for sim, stood_for in registry.STAND_INS.items() if t.producer in stood_for}
    return roles


def published_keys(role: str, rig: str, stand_ins: bool = False) -> list[str]:
    keys = []
    for t in registry.TOPICS:
        if role in publishers(t, stand_ins):
            keys.append(t.key(rig, role))
    return keys


def _rule(rule_id: str, flows: Iterable[str], messages: Iterable[str], keys: Iterable[str]) -> dict:
    return {
        "id": rule_id,
        "permission": "allow",
        "flows": list(flows),
        "messages": list(messages),
        "key_exprs": list(keys),
    }


def access_control(rig: str, stand_ins: bool = False) -> dict:
    """The `access_control` section of a router's zenoh config for rig `rig`; `stand_ins`: let the simulator
    publish the sensors' topics (registry.STAND_INS)."""
    everything = [registry.all_pattern(rig)]
    query_keys = [q.key(rig) for q in registry.QUERIES]
    rules = [
        _rule("router", ["ingress", "egress"], _ALL_MESSAGES, everything),
        _rule(
            "listen",
            ["ingress"],
            ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
            everything,
        ),
        # A declared publisher sends only while it knows of a subscriber: it must hear of their declarations.
        _rule("hear", ["egress"], ["put", "delete", "liveliness_token", "reply", "declare_subscriber"], everything),
        _rule("ask", ["ingress"], ["query"], query_keys),
    ]
    policies = [
        {"rules": ["router"], "subjects": [ROUTER_ROLE]},
        {"rules": ["listen", "hear"], "subjects": [TOOL_ROLE]},
    ]
    for role in sorted(ROLES - {ROUTER_ROLE, TOOL_ROLE}):
        own = [f"say_{role}", f"alive_{role}"]
        rules.append(_rule(own[0], ["ingress"], ["put", "delete"], published_keys(role, rig, stand_ins)))
        rules.append(_rule(own[1], ["ingress"], ["liveliness_token"], [registry.alive_key(rig, role)]))
        answers = [q.key(rig) for q in registry.QUERIES if q.producer == role]
        if answers:
            own.append(f"answer_{role}")
            rules.append(_rule(own[-1], ["ingress"], ["declare_queryable", "reply"], answers))
            rules.append(_rule(f"asked_{role}", ["egress"], ["query"], answers))
            own.append(f"asked_{role}")
        policies.append({"rules": [*own, "listen", "hear", "ask"], "subjects": [role]})
    subjects = [{"id": role, "cert_common_names": [role]} for role in sorted(ROLES)]
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
