# The one list of Wayfinder services: where each runs (profiles: helmet, backpack) and its settings.
# `docker compose --profile helmet up` on the helmet computer, `--profile backpack` on the backpack,
# or `wayfinder up` to run them all as local processes on one machine.
# Each host runs a router; every service talks to its own host's router only (127.0.0.1), and the helmet's router
# links to the backpack's, so the helmet's sonar -> guidance -> audio path never depends on the backpack. Between
# hosts everything travels as droppable (a cut or slow link can neither close the transport nor hold a publisher)
# and frames at a reduced rate: wayfinder/link.py decides per topic.
# On a rig every session is mutual TLS with the rig's certificates (`wayfinder certs -o certs --router-host
# <backpack address>`) and the routers let each role publish only its own topics (services/router/README.md).
# Each container mounts the rig's ca.pem and its own role's key and certificate, nothing else of ./certs (never
# ca.key): a service taken over cannot speak as another role.
# Settings are WF_* variables (see each service's README); WAYFINDER_* variables place the rig:
#   WAYFINDER_RIG            rig name in every key (wf/<rig>/...)
#   WAYFINDER_ROUTER_PORT    router port (7447)
#   WAYFINDER_BIND           address the router listens on: 127.0.0.1 on the helmet, the link's address (or
#                            0.0.0.0) on the backpack, where the helmet's router connects
#   WAYFINDER_PEER_ROUTER    the helmet's router links here: tls/<backpack address>:7447 (empty on the backpack)
#   WAYFINDER_LINK_INTERFACE the network interface of the helmet-backpack link (for the routers' link policy)
#   WAYFINDER_CERTS          the certificates folder (/app/certs, from ./certs); empty: no TLS (one machine)
#   WAYFINDER_TRANSPORT      tls on a rig; tcp without certificates (`wayfinder up`, `wayfinder eval`)
#   WAYFINDER_RECORDINGS     where the recorder writes (recordings/)
#   WAYFINDER_RT_PRIORITY    the safety path's real-time priority (10); 0 where all runs on one machine (`wayfinder
#                            up`, `wayfinder eval`), which shares its cores with everything else
#   WAYFINDER_DEPTH_RT_PRIORITY depth's (5: below the safety path, above detection and segmentation); 0 on one
#                            machine
#   WAYFINDER_CLOCK          host (a rig), or sim: every service takes its time from the simulator (`wayfinder eval`,
#                            `wayfinder demo`, and `wayfinder up` with the sim set it)
name: wayfinder

x-service: &service
  image: wayfinder:latest
  build:
    context: .
    dockerfile: deploy/Dockerfile
  # Host networking and IPC: a service reaches its host's router on 127.0.0.1 and shares frames through /dev/shm.
  network_mode: host
  ipc: host
  init: true
  restart: unless-stopped
  stop_grace_period: 3s
  logging:
    driver: json-file
    options: { max-size: "10m", max-file: "3" }

# Every service's healthcheck is `wayfinder status --check <name>`: alive, its 1 Hz health heard, not ERROR.
x-health: &health
  interval: 5s
  timeout: 4s
  retries: 3
  start_period: 10s

# CPU and memory limits on every service beside the safety path (sonar, guidance, audio, router have none), so a
# runaway one cannot starve it; each well above what it uses (`wayfinder status`: cpu%, rss).

# The safety path (the routers, sonar, guidance, audio; the simulator's bus threads in the sensors' place) runs under
# real-time scheduling (WF_RT_PRIORITY, wayfinder/realtime.py), which a non-root process may use up to its rtprio
# limit: a sweep then reaches guidance in under 1 ms however busy the computer is (5-9 ms p99 at load 2-6 without).
# Depth runs in real time too, below them: its threads escape its CPU limit, and what bounds them is its one frame at a
# time (a third of 2 cores at 320x240, 15 Hz) and the kernel's 5 % kept for normal threads.
x-realtime: &realtime
  rtprio: 10

x-bus: &bus
  WF_RIG: ${WAYFINDER_RIG:-rig0}
  WF_ZENOH_CONNECT: ${WAYFINDER_TRANSPORT:-tls}/127.0.0.1:${WAYFINDER_ROUTER_PORT:-7447}
  WF_ZENOH_LISTEN: tcp/127.0.0.1:0
  WF_TLS_DIR: ${WAYFINDER_CERTS-/app/certs}
  WF_CLOCK: ${WAYFINDER_CLOCK:-host}

services:
  router:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/router.pem:/app/certs/router.pem:ro
      - ./certs/router.key:/app/certs/router.key:ro
    command: ["wayfinder", "run", "router"]
    ulimits: *realtime
    environment:
      WF_RT_PRIORITY: ${WAYFINDER_RT_PRIORITY:-10}
      WF_RIG: ${WAYFINDER_RIG:-rig0}
      WF_ZENOH_CONNECT: ${WAYFINDER_PEER_ROUTER:-}
      WF_ZENOH_LISTEN: ${WAYFINDER_TRANSPORT:-tls}/${WAYFINDER_BIND:-127.0.0.1}:${WAYFINDER_ROUTER_PORT:-7447}
      WF_ZENOH_LINK_INTERFACES: ${WAYFINDER_LINK_INTERFACE:-}
      WF_TLS_DIR: ${WAYFINDER_CERTS-/app/certs}
      # The simulator may publish in place of the sensors (`--profile sim` on a test rig only).
      WF_ACL_STAND_INS: ${WAYFINDER_STAND_INS:-false}
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "router"]

  recorder:
    <<: *service
    profiles: [backpack]
    command: ["wayfinder", "run", "recorder"]
    deploy:
      resources:
        limits: { cpus: "1.0", memory: 1g }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "recorder"]
    environment:
      <<: *bus
      WF_RECORDER_OUTPUT: ${WAYFINDER_RECORDINGS:-recordings}/{rig}-{time}.mcap
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/recorder.pem:/app/certs/recorder.pem:ro
      - ./certs/recorder.key:/app/certs/recorder.key:ro
      - ./recordings:/app/recordings
    depends_on:
      router:
        condition: service_healthy

  # Stand-in for the helmet and belt sensors: `wayfinder up --replace camera=sim`, `wayfinder demo`,
  # `wayfinder eval`. Also publishes the ground truth (sim/truth/*) for evaluation.
  sim:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/sim.pem:/app/certs/sim.pem:ro
      - ./certs/sim.key:/app/certs/sim.key:ro
    profiles: [sim]
    # With the simulator's extra (pybullet): linux/amd64 only.
    image: wayfinder-sim:latest
    platform: linux/amd64
    build:
      context: .
      dockerfile: deploy/Dockerfile
      args: { WAYFINDER_EXTRAS: sim }
    restart: on-failure
    command: ["wayfinder", "run", "sim"]
    ulimits: *realtime
    deploy:
      resources:
        limits: { cpus: "2.0", memory: 4g }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "sim"]
    environment:
      <<: *bus
      WF_RT_PRIORITY: ${WAYFINDER_RT_PRIORITY:-10}
      WF_SIM_SCENARIO: ${WAYFINDER_SCENARIO:-straight_sidewalk}
      WF_SIM_SPEED: ${WAYFINDER_SIM_SPEED:-1}
      WF_SIM_REPORT: ${WAYFINDER_SIM_REPORT:-}

  sonar:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/sonar.pem:/app/certs/sonar.pem:ro
      - ./certs/sonar.key:/app/certs/sonar.key:ro
    profiles: [helmet]
    command: ["wayfinder", "run", "sonar"]
    ulimits: *realtime
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "sonar"]
    devices:
      - ${WAYFINDER_SONAR_PORT:-/dev/ttyACM0}:/dev/ttyACM0
    environment:
      <<: *bus
      WF_RT_PRIORITY: ${WAYFINDER_RT_PRIORITY:-10}
      WF_SONAR_PORT: /dev/ttyACM0

  gnss:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/gnss.pem:/app/certs/gnss.pem:ro
      - ./certs/gnss.key:/app/certs/gnss.key:ro
    profiles: [helmet]
    command: ["wayfinder", "run", "gnss"]
    deploy:
      resources:
        limits: { cpus: "0.25", memory: 256m }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "gnss"]
    devices:
      - ${WAYFINDER_GNSS_PORT:-/dev/ttyUSB0}:/dev/ttyUSB0
    environment:
      <<: *bus
      WF_GNSS_PORT: /dev/ttyUSB0
      WF_GNSS_RECEIVER: ${WAYFINDER_GNSS_RECEIVER:-mtk}

  imu:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/imu.pem:/app/certs/imu.pem:ro
      - ./certs/imu.key:/app/certs/imu.key:ro
    profiles: [helmet]
    command: ["wayfinder", "run", "imu"]
    deploy:
      resources:
        limits: { cpus: "0.5", memory: 256m }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "imu"]
    devices:
      - ${WAYFINDER_IMU_PORT:-/dev/ttyS0}:/dev/ttyS0
    environment:
      <<: *bus
      WF_IMU_PORT: /dev/ttyS0

  localization:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/localization.pem:/app/certs/localization.pem:ro
      - ./certs/localization.key:/app/certs/localization.key:ro
    profiles: [helmet]
    command: ["wayfinder", "run", "localization"]
    deploy:
      resources:
        limits: { cpus: "0.5", memory: 512m }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "localization"]
    environment:
      <<: *bus
      WF_LOCALIZATION_USER_HEIGHT_M: ${WAYFINDER_USER_HEIGHT_M:-1.75}

  camera:
    <<: *service
    profiles: [helmet]
    command: ["wayfinder", "run", "camera"]
    deploy:
      resources:
        limits: { cpus: "1.0", memory: 1g }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "camera"]
    devices:
      - ${WAYFINDER_CAMERA_DEVICE:-/dev/video0}:/dev/video0
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/camera.pem:/app/certs/camera.pem:ro
      - ./certs/camera.key:/app/certs/camera.key:ro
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
    deploy:
      resources:
        limits: { cpus: "1.0", memory: 2g }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "routing"]
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/routing.pem:/app/certs/routing.pem:ro
      - ./certs/routing.key:/app/certs/routing.key:ro
      - ./maps:/app/maps:ro
    environment:
      <<: *bus
      # `wayfinder map build FILE.osm.pbf` writes maps/<name>.graph.npz (the setup builds Monaco's).
      WF_ROUTING_MAP: ${WAYFINDER_MAP:-maps/monaco.graph.npz}
      WF_ROUTING_PROFILE: ${WAYFINDER_ROUTE_PROFILE:-}
      WF_ROUTING_DESTINATION: ${WAYFINDER_DESTINATION:-}

  depth:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/depth.pem:/app/certs/depth.pem:ro
      - ./certs/depth.key:/app/certs/depth.key:ro
    profiles: [backpack]
    command: ["wayfinder", "run", "depth"]
    deploy:
      resources:
        limits: { cpus: "2.0", memory: 2g }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "depth"]
    ulimits: *realtime
    environment:
      <<: *bus
      WF_DEPTH_INPUT: ${WAYFINDER_DEPTH_INPUT:-stereo}
      # Real time below the safety path: the obstacles from a frame before detection's and segmentation's work on it.
      WF_RT_PRIORITY: ${WAYFINDER_DEPTH_RT_PRIORITY:-5}

  # Beside depth on the backpack: the detector and the box strips share its frames and its GPU, if any.
  detection:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/detection.pem:/app/certs/detection.pem:ro
      - ./certs/detection.key:/app/certs/detection.key:ro
    profiles: [backpack]
    command: ["wayfinder", "run", "detection"]
    deploy:
      resources:
        limits: { cpus: "2.0", memory: 2g }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "detection"]
    environment:
      <<: *bus
      WF_DETECTION_INPUT: ${WAYFINDER_DEPTH_INPUT:-stereo}
      # false: class-agnostic tracks only (the simulator's plain shapes are nothing a COCO detector knows).
      WF_DETECTION_DETECT_OBJECTS: ${WAYFINDER_DETECT_OBJECTS:-true}

  # Beside depth and detection on the backpack: the walkable area from the same frames, on depth's ground plane.
  segmentation:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/segmentation.pem:/app/certs/segmentation.pem:ro
      - ./certs/segmentation.key:/app/certs/segmentation.key:ro
    profiles: [backpack]
    command: ["wayfinder", "run", "segmentation"]
    deploy:
      resources:
        limits: { cpus: "1.0", memory: 1g }
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "segmentation"]
    environment:
      <<: *bus
      WF_SEGMENTATION_INPUT: ${WAYFINDER_DEPTH_INPUT:-stereo}
      # Advisory: on a busy CPU its frames wait for depth's and detection's, not theirs for its.
      WF_NICE: "10"

  audio:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/audio.pem:/app/certs/audio.pem:ro
      - ./certs/audio.key:/app/certs/audio.key:ro
    profiles: [helmet]
    command: ["wayfinder", "run", "audio"]
    ulimits: *realtime
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "audio"]
    devices:
      - /dev/snd:/dev/snd
    environment:
      <<: *bus
      WF_RT_PRIORITY: ${WAYFINDER_RT_PRIORITY:-10}
      # A WAV file instead of the sound card (the demo writes one); empty: the sound card.
      WF_AUDIO_WAV_PATH: ${WAYFINDER_AUDIO_WAV:-}

  # On the helmet with sonar and audio: the belt-to-ear warning path stays on one computer.
  guidance:
    <<: *service
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/guidance.pem:/app/certs/guidance.pem:ro
      - ./certs/guidance.key:/app/certs/guidance.key:ro
    profiles: [helmet]
    command: ["wayfinder", "run", "guidance"]
    ulimits: *realtime
    healthcheck:
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "guidance"]
    environment:
      <<: *bus
      WF_RT_PRIORITY: ${WAYFINDER_RT_PRIORITY:-10}
      WF_GUIDANCE_PROFILE: ${WAYFINDER_GUIDANCE_PROFILE:-default}

  # The remote monitoring dashboard: the walk live in a browser, and the operator's commands. It refuses to start
  # without WAYFINDER_DASHBOARD_PASSWORD (there is no default one); it listens on WAYFINDER_DASHBOARD_HOST only.
  dashboard:
    <<: *service
    profiles: [backpack]
    command: ["wayfinder", "run", "dashboard"]
    deploy:
      resources:
        limits: { cpus: "1.0", memory: 1g }
    volumes:
      - ./certs/ca.pem:/app/certs/ca.pem:ro
      - ./certs/dashboard.pem:/app/certs/dashboard.pem:ro
      - ./certs/dashboard.key:/app/certs/dashboard.key:ro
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
      <<: *health
      test: ["CMD", "wayfinder", "status", "--check", "dashboard"]
