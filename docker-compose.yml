# The one list of Wayfinder services: where each runs (profiles: helmet, backpack) and its settings.
# `docker compose --profile helmet up` on the helmet computer, `--profile backpack` on the backpack,
# or `wayfinder up` to run them all as local processes on one machine.
# Settings are WF_* variables (see each service's README); WAYFINDER_* variables place the rig:
#   WAYFINDER_RIG          rig name in every key (wf/<rig>/...)
#   WAYFINDER_ROUTER_HOST  host whose router the services connect to
#   WAYFINDER_ROUTER_PORT  router port (7447)
#   WAYFINDER_BIND         address the router and peers listen on (0.0.0.0 on a rig)
#   WAYFINDER_CLOCK        host (a rig), or sim: every service takes its time from the simulator (`wayfinder eval`,
#                          `wayfinder demo`, and `wayfinder up` with the sim set it)
name: wayfinder

x-service: &service
  image: wayfinder:latest
  build:
    context: .
    dockerfile: deploy/Dockerfile
  # Host networking and IPC: zenoh peers reach each other directly and share frames through /dev/shm.
  network_mode: host
  ipc: host
  restart: unless-stopped
  stop_grace_period: 3s

x-bus: &bus
  WF_RIG: ${WAYFINDER_RIG:-rig0}
  WF_ZENOH_CONNECT: tcp/${WAYFINDER_ROUTER_HOST:-127.0.0.1}:${WAYFINDER_ROUTER_PORT:-7447}
  WF_ZENOH_LISTEN: tcp/${WAYFINDER_BIND:-0.0.0.0}:0
  WF_CLOCK: ${WAYFINDER_CLOCK:-host}

services:
  router:
    <<: *service
    command: ["wayfinder", "run", "router"]
    environment:
      WF_RIG: ${WAYFINDER_RIG:-rig0}
      WF_ZENOH_CONNECT: ""
      WF_ZENOH_LISTEN: tcp/${WAYFINDER_BIND:-0.0.0.0}:${WAYFINDER_ROUTER_PORT:-7447}
    healthcheck:
      test: ["CMD", "wayfinder", "status", "--check", "router"]
      interval: 5s
      timeout: 3s
      retries: 3
      start_period: 5s

  recorder:
    <<: *service
    profiles: [backpack]
    command: ["wayfinder", "run", "recorder"]
    environment:
      <<: *bus
      WF_RECORDER_OUTPUT: recordings/{rig}-{time}.mcap
    volumes:
      - ./recordings:/app/recordings
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "wayfinder", "status", "--check", "recorder"]
      interval: 5s
      timeout: 3s
      retries: 3
      start_period: 5s

  # Stand-in for the helmet and belt sensors: `wayfinder up --replace camera=sim`, `wayfinder demo`,
  # `wayfinder eval`. Also publishes the ground truth (sim/truth/*) for evaluation.
  sim:
    <<: *service
    profiles: [sim]
    restart: on-failure
    command: ["wayfinder", "run", "sim"]
    environment:
      <<: *bus
      WF_SIM_SCENARIO: ${WAYFINDER_SCENARIO:-straight_sidewalk}
      WF_SIM_SPEED: ${WAYFINDER_SIM_SPEED:-1}
      WF_SIM_REPORT: ${WAYFINDER_SIM_REPORT:-}

  sonar:
    <<: *service
    profiles: [helmet]
    command: ["wayfinder", "run", "sonar"]
    devices:
      - ${WAYFINDER_SONAR_PORT:-/dev/ttyACM0}:/dev/ttyACM0
    environment:
      <<: *bus
      WF_SONAR_PORT: /dev/ttyACM0

  gnss:
    <<: *service
    profiles: [helmet]
    command: ["wayfinder", "run", "gnss"]
    devices:
      - ${WAYFINDER_GNSS_PORT:-/dev/ttyUSB0}:/dev/ttyUSB0
    environment:
      <<: *bus
      WF_GNSS_PORT: /dev/ttyUSB0
      WF_GNSS_RECEIVER: ${WAYFINDER_GNSS_RECEIVER:-mtk}

  imu:
    <<: *service
    profiles: [helmet]
    command: ["wayfinder", "run", "imu"]
    devices:
      - ${WAYFINDER_IMU_PORT:-/dev/ttyS0}:/dev/ttyS0
    environment:
      <<: *bus
      WF_IMU_PORT: /dev/ttyS0

  localization:
    <<: *service
    profiles: [helmet]
    command: ["wayfinder", "run", "localization"]
    environment:
      <<: *bus
      WF_LOCALIZATION_USER_HEIGHT_M: ${WAYFINDER_USER_HEIGHT_M:-1.75}

  camera:
    <<: *service
    profiles: [helmet]
    command: ["wayfinder", "run", "camera"]
    devices:
      - ${WAYFINDER_CAMERA_DEVICE:-/dev/video0}:/dev/video0
    volumes:
      - ./deploy/calibration:/app/deploy/calibration:ro
    environment:
      <<: *bus
      WF_CAMERA_SOURCE: device
      WF_CAMERA_URI: /dev/video0
      WF_CAMERA_LAYOUT: ${WAYFINDER_CAMERA_LAYOUT:-mono}
      WF_CAMERA_CALIBRATION: ${WAYFINDER_CAMERA_CALIBRATION:-}

  routing:
    <<: *service
    profiles: [backpack]
    command: ["wayfinder", "run", "routing"]
    volumes:
      - ./maps:/app/maps:ro
    environment:
      <<: *bus
      # `wayfinder map build FILE.osm.pbf` writes maps/<name>.graph.npz (the setup builds Monaco's).
      WF_ROUTING_MAP: ${WAYFINDER_MAP:-maps/monaco.graph.npz}
      WF_ROUTING_PROFILE: ${WAYFINDER_ROUTE_PROFILE:-}
      WF_ROUTING_DESTINATION: ${WAYFINDER_DESTINATION:-}

  depth:
    <<: *service
    profiles: [backpack]
    command: ["wayfinder", "run", "depth"]
    environment:
      <<: *bus
      WF_DEPTH_INPUT: ${WAYFINDER_DEPTH_INPUT:-stereo}

  # Beside depth on the backpack: the detector and the box strips share its frames and its GPU, if any.
  detection:
    <<: *service
    profiles: [backpack]
    command: ["wayfinder", "run", "detection"]
    environment:
      <<: *bus
      WF_DETECTION_INPUT: ${WAYFINDER_DEPTH_INPUT:-stereo}
      # false: class-agnostic tracks only (the simulator's plain shapes are nothing a COCO detector knows).
      WF_DETECTION_DETECT_OBJECTS: ${WAYFINDER_DETECT_OBJECTS:-true}

  # Beside depth and detection on the backpack: the walkable area from the same frames, on depth's ground plane.
  segmentation:
    <<: *service
    profiles: [backpack]
    command: ["wayfinder", "run", "segmentation"]
    environment:
      <<: *bus
      WF_SEGMENTATION_INPUT: ${WAYFINDER_DEPTH_INPUT:-stereo}

  audio:
    <<: *service
    profiles: [helmet]
    command: ["wayfinder", "run", "audio"]
    devices:
      - /dev/snd:/dev/snd
    environment:
      <<: *bus
      # A WAV file instead of the sound card (the demo writes one); empty: the sound card.
      WF_AUDIO_WAV_PATH: ${WAYFINDER_AUDIO_WAV:-}

  # On the helmet with sonar and audio: the belt-to-ear warning path stays on one computer.
  guidance:
    <<: *service
    profiles: [helmet]
    command: ["wayfinder", "run", "guidance"]
    environment:
      <<: *bus
      WF_GUIDANCE_PROFILE: ${WAYFINDER_GUIDANCE_PROFILE:-default}

  # The remote monitoring dashboard: the walk live in a browser, and the operator's commands. It refuses to start
  # without WAYFINDER_DASHBOARD_PASSWORD (there is no default one); it listens on WAYFINDER_DASHBOARD_HOST only.
  dashboard:
    <<: *service
    profiles: [backpack]
    command: ["wayfinder", "run", "dashboard"]
    volumes:
      - ./maps:/app/maps:ro
      - ${WAYFINDER_DASHBOARD_TLS_DIR:-./deploy/tls}:/app/deploy/tls:ro
    environment:
      <<: *bus
      WF_DASHBOARD_HOST: ${WAYFINDER_DASHBOARD_HOST:-127.0.0.1}
      WF_DASHBOARD_PORT: ${WAYFINDER_DASHBOARD_PORT:-8080}
      WF_DASHBOARD_OPERATOR_PASSWORD: ${WAYFINDER_DASHBOARD_PASSWORD:-}
      WF_DASHBOARD_VIEWER_PASSWORD: ${WAYFINDER_DASHBOARD_VIEWER_PASSWORD:-}
      WF_DASHBOARD_MAP: ${WAYFINDER_MAP:-maps/monaco.graph.npz}
      # deploy/tls/dashboard.crt and .key (as mounted above) for https; empty: plain http.
      WF_DASHBOARD_TLS_CERT: ${WAYFINDER_DASHBOARD_TLS_CERT:-}
      WF_DASHBOARD_TLS_KEY: ${WAYFINDER_DASHBOARD_TLS_KEY:-}
    depends_on:
      router:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "wayfinder", "status", "--check", "dashboard"]
      interval: 5s
      timeout: 3s
      retries: 3
      start_period: 10s
