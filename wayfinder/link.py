"""What crosses the helmet-backpack link, and how: the routers' policy on the link's network interfaces.

Inside a host every topic keeps the registry's quality of service (safety topics BLOCK: none is lost). On the link
every message goes out droppable: a message that blocks on a cut or slow link holds the router's thread for its
sender, hence the sender (a local publisher stalls), and after a while zenoh closes the transport ("Unable to push
non droppable network message"); a dropped sample is only one lost, and the next one is newer. Frames are the
link's bulk: they cross at most at LINK_FRAME_HZ, so that on a slow link the backpack gets fewer frames, not late
ones. Everything else is small and crosses as it is (the backpack records it; the helmet needs the backpack's
obstacles and route).
"""

from __future__ import annotations

from wayfinder import registry

LINK_FRAME_HZ = 5.0
# While the link is down the router tries it this often (a refused or unreachable connect fails at once): the
# backpack is back at most this long after the link, where the services' 500 ms would take up to half a second.
RECONNECT_MS = 100
# A link whose lease expires (it was cut) is closed only once its sender's pending write returns (zenoh issue
# 1886): with the socket's send buffer full, that waits for the link to come back and TCP's backed-off
# retransmission to get through, so the other host's services stayed alive to this one through a 10 s cut and came
# back 3.3-3.7 s after it, in every cut with frames crossing. Room for what the link carries in one lease (frames
# at LINK_FRAME_HZ) lets the close come with the lease (0.6-0.8 s into the cut, back 0.1-0.2 s after it); small
# enough that a slow link is not a deep queue (0.4 s at 20 Mbit/s). The size goes on each endpoint (`#so_sndbuf=`):
# zenoh 1.10 leaves TLS sockets at the kernel's 64 KiB under `transport/link/tls/so_sndbuf`, which one frame fills.
SEND_BUFFER_BYTES = 1 << 20


def with_send_buffer(endpoint: str) -> str:
    """`endpoint` with the link's send buffer in its config part (after `#`, entries joined by `;`)."""
    return f"{endpoint}{';' if '#' in endpoint else '#'}so_sndbuf={SEND_BUFFER_BYTES}"


def frame_topics() -> list[registry.Topic]:
    return [t for t in registry.TOPICS if t.qos == registry.FRAME]


def link_policy(rig: str, interfaces: list[str]) -> dict[str, object]:
    """The `qos` and `downsampling` sections of a router's zenoh config for a link on `interfaces`."""
    everything = [registry.all_pattern(rig)]
    return {
        "qos": {
            "network": [
                {
                    "id": "link_droppable",
                    "interfaces": interfaces,
                    "flows": ["egress"],
                    "messages": ["put", "delete"],
                    "key_exprs": everything,
                    "overwrite": {"congestion_control": "drop"},
                }
            ]
        },
        "downsampling": [
            {
                "id": "link_frames",
                "interfaces": interfaces,
                "flows": ["egress"],
                "messages": ["put"],
                "rules": [{"key_expr": t.key(rig), "freq": LINK_FRAME_HZ} for t in frame_topics()],
            }
        ],
    }
