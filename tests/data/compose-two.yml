# Two small services for the launcher test: the router and a recorder writing under WAYFINDER_TEST_DIR.
services:
  router:
    image: wayfinder:latest
    command: ["wayfinder", "run", "router"]
    environment:
      WF_RIG: ${WAYFINDER_RIG:-rig0}
      WF_ZENOH_CONNECT: ""
      WF_ZENOH_LISTEN: tcp/${WAYFINDER_BIND:-0.0.0.0}:${WAYFINDER_ROUTER_PORT:-7447}
  recorder:
    image: wayfinder:latest
    profiles: [backpack]
    command: wayfinder run recorder --set output=${WAYFINDER_TEST_DIR}/walk-{time}.mcap
    environment:
      - WF_RIG=${WAYFINDER_RIG:-rig0}
      - WF_ZENOH_CONNECT=tcp/127.0.0.1:${WAYFINDER_ROUTER_PORT:-7447}
      - WF_ZENOH_LISTEN=tcp/127.0.0.1:0
    # Short, so that the test sees a hung recorder restarted soon (compose's defaults are 30 s x 3).
    healthcheck:
      test: ["CMD", "wayfinder", "status", "--check", "recorder"]
      interval: 1s
      retries: 2
      start_period: 5s
  helmet_recorder:
    image: wayfinder:latest
    profiles: [helmet]
    command: ["wayfinder", "run", "recorder"]
