# rackscan: the five services and one simulated AGV. From the repo root:
#   docker compose -p rackscan -f deploy/compose.yaml up --build
# Peers reach each other by service name (the addresses in deploy/config/*.pbtxt); only gRPC and metrics
# ports are published, on the host's loopback.

x-build: &build
  context: ..
  dockerfile: deploy/docker/Dockerfile

x-healthcheck: &healthcheck
  interval: 10s
  timeout: 5s
  retries: 3
  start_period: 30s

services:
  sensing:
    build: { <<: *build, target: sensing }
    image: rackscan-sensing:latest
    ports: ["127.0.0.1:50051:50051", "127.0.0.1:9151:9151"]
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_grace_period: 10s
    healthcheck:
      <<: *healthcheck
      test: ["CMD", "rackscan-probe", "--address", "127.0.0.1:50051"]
    restart: unless-stopped

  vehicle-detection:
    build: { <<: *build, target: vehicle-detection }
    image: rackscan-vehicle-detection:latest
    ports: ["127.0.0.1:50052:50052", "127.0.0.1:9152:9152"]
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_grace_period: 10s
    healthcheck:
      <<: *healthcheck
      test: ["CMD", "rackscan-probe", "--address", "127.0.0.1:50052"]
    depends_on:
      sensing: { condition: service_healthy }
    restart: unless-stopped

  inventory-mapping:
    build: { <<: *build, target: inventory-mapping }
    image: rackscan-inventory-mapping:latest
    ports: ["127.0.0.1:50053:50053", "127.0.0.1:9153:9153"]
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_grace_period: 15s
    volumes:
      - inventory-db:/var/lib/rackscan
    healthcheck:
      <<: *healthcheck
      test: ["CMD", "rackscan-probe", "--address", "127.0.0.1:50053"]
    depends_on:
      sensing: { condition: service_healthy }
    restart: unless-stopped

  navigation:
    build: { <<: *build, target: navigation }
    image: rackscan-navigation:latest
    ports: ["127.0.0.1:50054:50054", "127.0.0.1:9154:9154"]
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_grace_period: 10s
    healthcheck:
      <<: *healthcheck
      test: ["CMD", "rackscan-probe", "--address", "127.0.0.1:50054"]
    depends_on:
      sensing: { condition: service_healthy }
      vehicle-detection: { condition: service_healthy }
      inventory-mapping: { condition: service_healthy }
    restart: unless-stopped

  speech-intent:
    build: { <<: *build, target: speech-intent }
    image: rackscan-speech-intent:latest
    ports: ["127.0.0.1:50055:50055", "127.0.0.1:9155:9155"]
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_grace_period: 10s
    healthcheck:
      <<: *healthcheck
      test: ["CMD", "rackscan-probe", "--address", "127.0.0.1:50055"]
    depends_on:
      navigation: { condition: service_healthy }
      inventory-mapping: { condition: service_healthy }
    restart: unless-stopped

  sim:
    build: { <<: *build, target: sim }
    image: rackscan-sim:latest
    command: ["--warehouse", "medium", "--vehicles", "1", "--seed", "1"]
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_grace_period: 10s
    healthcheck:
      <<: *healthcheck
      start_period: 10s
      # A client with no server of its own: healthy while its process (PID 1) runs.
      test: ["CMD", "/bin/sh", "-c", "kill -0 1"]
    depends_on:
      sensing: { condition: service_healthy }
      navigation: { condition: service_healthy }
    restart: unless-stopped

volumes:
  inventory-db: {}
