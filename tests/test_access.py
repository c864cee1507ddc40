"""The routers' access control as generated from the registry (issue 17): who may publish what."""

from __future__ import annotations

import pytest

from wayfinder import access, registry

pytestmark = pytest.mark.unit
RIG = "rig0"


def allowed(acl: dict, role: str, message: str, flow: str = "ingress") -> set[str]:
    """Keys on which `role` may send `message` (ingress: to the router)."""
    policy = next(p for p in acl["policies"] if role in p["subjects"])
    rules = [r for r in acl["rules"] if r["id"] in policy["rules"]]
    return {k for r in rules if message in r["messages"] and flow in r["flows"] for k in r["key_exprs"]}


def test_each_topic_is_published_only_by_its_producer():
    acl = access.access_control(RIG)
    for t in registry.TOPICS:
        if t.producer == registry.EVERY_SERVICE:
            continue
        may = {role for role in access.ROLES if t.key(RIG) in allowed(acl, role, "put")} - {access.ROUTER_ROLE}
        assert may == {t.producer, *t.also_published_by}, t.name
    command = registry.topic("user.command").key(RIG)
    assert {r for r in access.ROLES if command in allowed(acl, r, "put")} == {"dashboard", "controls"}


def test_health_and_liveliness_only_under_the_roles_own_name():
    acl = access.access_control(RIG)
    for role in access.ROLES - {access.ROUTER_ROLE, access.TOOL_ROLE}:
        assert allowed(acl, role, "liveliness_token") == {registry.alive_key(RIG, role)}
        assert registry.topic("health").key(RIG, role) in allowed(acl, role, "put")
        others = {registry.topic("health").key(RIG, r) for r in access.ROLES - {role}}
        assert not others & allowed(acl, role, "put")
    assert not allowed(acl, access.TOOL_ROLE, "put") and not allowed(acl, access.TOOL_ROLE, "liveliness_token")


def test_only_the_router_that_answers_a_query_declares_its_queryable():
    acl = access.access_control(RIG)
    route_query = registry.ROUTE_QUERY.key(RIG)
    others = access.ROLES - {access.ROUTER_ROLE}
    assert {r for r in others if route_query in allowed(acl, r, "declare_queryable")} == {"routing"}


def test_the_routers_forward_everything_to_each_other():
    acl = access.access_control(RIG)
    for flow in ("ingress", "egress"):
        assert allowed(acl, access.ROUTER_ROLE, "put", flow) == {registry.all_pattern(RIG)}


def test_the_simulator_stands_in_for_the_sensors_only_when_the_router_is_told():
    from services.sim.service import OUTPUTS as SIM_OUTPUTS  # here: it needs the simulator's extra

    real, simulated = access.access_control(RIG), access.access_control(RIG, stand_ins=True)
    sonar = registry.topic("sonar.ranges").key(RIG)
    assert sonar not in allowed(real, "sim", "put")
    assert sonar in allowed(simulated, "sim", "put")
    for name in SIM_OUTPUTS:  # everything the simulator publishes is its own or a sensor's it stands in for
        assert registry.topic(name).key(RIG) in allowed(simulated, "sim", "put"), name
