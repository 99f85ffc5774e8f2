# syntax=docker/dockerfile:1
# rackscan: one shared build stage, one small runtime stage (target) per service.
#
#   docker build -f deploy/docker/Dockerfile --target sensing -t rackscan-sensing .      (from the repo root)
#
# Targets: sensing, vehicle-detection, inventory-mapping, navigation, speech-intent, sim.
# Runtime package lists: the Debian packages that own each binary's direct DT_NEEDED libraries, derived with
# `tests/deploy/check_deploy.py runtime-libs` (ctest deploy_runtime-libs) from the binaries of the build stage;
# apt pulls their own dependencies. libc6 and libgcc-s1 are already in debian:12-slim. Every runtime stage
# re-checks with ldd that no library is missing, so a stale list fails the image build instead of the container.

########## build: the whole repo, deploy/install_deps.sh, CMake Release ##########
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY deploy/install_deps.sh /src/deploy/install_deps.sh
# The package layer is cached on install_deps.sh alone; buf (npm) is only for proto lint, not needed here.
RUN RACKSCAN_SKIP_NPM=1 /src/deploy/install_deps.sh && rm -rf /var/lib/apt/lists/*
COPY . /src
RUN cmake -S /src -B /src/build -G Ninja -DCMAKE_BUILD_TYPE=Release \
 && cmake --build /src/build -j"$(nproc)" --target \
      rackscan-sensing rackscan-vehicle-detection rackscan-inventory-mapping rackscan-navigation \
      rackscan-speech-intent rackscan-sim rackscan-probe \
 && mkdir -p /src/services/navigation/explore/policy /src/services/inventory_mapping/detection/builtin/model

########## runtime-base: debian:12-slim, the non-root user and the health probe ##########
FROM debian:12-slim AS runtime-base
ENV DEBIAN_FRONTEND=noninteractive
RUN groupadd --system --gid 10001 rackscan \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin rackscan \
 && apt-get update -q \
 && apt-get install -y -q --no-install-recommends libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 libstdc++6 zlib1g \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/bin/rackscan-probe /usr/local/bin/rackscan-probe
RUN ! ldd /usr/local/bin/rackscan-probe | grep 'not found'

########## sensing: gRPC 50051, metrics 9151 ##########
FROM runtime-base AS sensing
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 \
      libspdlog1.10 libfmt9 libcpp-httplib0.11 libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/bin/rackscan-sensing /usr/local/bin/rackscan-sensing
COPY --from=build /src/deploy/config/sensing.pbtxt /etc/rackscan/sensing.pbtxt
RUN ! ldd /usr/local/bin/rackscan-sensing | grep 'not found'
USER 10001:10001
EXPOSE 50051 9151
HEALTHCHECK --interval=10s --timeout=5s --start-period=20s --retries=3 \
  CMD ["rackscan-probe", "--address", "127.0.0.1:50051"]
ENTRYPOINT ["rackscan-sensing", "--config", "/etc/rackscan/sensing.pbtxt", "--listen", "0.0.0.0:50051", "--metrics", "0.0.0.0:9151"]

########## vehicle-detection: gRPC 50052, metrics 9152 ##########
FROM runtime-base AS vehicle-detection
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 \
      libspdlog1.10 libfmt9 libcpp-httplib0.11 \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/bin/rackscan-vehicle-detection /usr/local/bin/rackscan-vehicle-detection
COPY --from=build /src/deploy/config/vehicle_detection.pbtxt /etc/rackscan/vehicle_detection.pbtxt
RUN ! ldd /usr/local/bin/rackscan-vehicle-detection | grep 'not found'
USER 10001:10001
EXPOSE 50052 9152
HEALTHCHECK --interval=10s --timeout=5s --start-period=20s --retries=3 \
  CMD ["rackscan-probe", "--address", "127.0.0.1:50052"]
ENTRYPOINT ["rackscan-vehicle-detection", "--config", "/etc/rackscan/vehicle_detection.pbtxt", "--listen", "0.0.0.0:50052", "--metrics", "0.0.0.0:9152"]

########## inventory-mapping: gRPC 50053, metrics 9153, SQLite in /var/lib/rackscan (a volume) ##########
FROM runtime-base AS inventory-mapping
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 \
      libspdlog1.10 libfmt9 libcpp-httplib0.11 libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 \
      libopencv-dnn406 libpcl-common1.13 libpcl-filters1.13 libpcl-sample-consensus1.13 libpcl-segmentation1.13 \
      libsqlite3-0 libtorch1.13 \
 && rm -rf /var/lib/apt/lists/* \
 && install -d -o 10001 -g 10001 -m 0750 /var/lib/rackscan
COPY --from=build /src/build/bin/rackscan-inventory-mapping /usr/local/bin/rackscan-inventory-mapping
# The built-in detector's weights are found through a path compiled into the binary (the build stage's source tree).
COPY --from=build /src/services/inventory_mapping/detection/builtin/model /src/services/inventory_mapping/detection/builtin/model
COPY --from=build /src/deploy/config/inventory_mapping.pbtxt /etc/rackscan/inventory_mapping.pbtxt
RUN ! ldd /usr/local/bin/rackscan-inventory-mapping | grep 'not found'
USER 10001:10001
VOLUME ["/var/lib/rackscan"]
EXPOSE 50053 9153
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD ["rackscan-probe", "--address", "127.0.0.1:50053"]
ENTRYPOINT ["rackscan-inventory-mapping", "--config", "/etc/rackscan/inventory_mapping.pbtxt", "--listen", "0.0.0.0:50053", "--metrics", "0.0.0.0:9153"]

########## navigation: gRPC 50054, metrics 9154 ##########
FROM runtime-base AS navigation
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 \
      libspdlog1.10 libfmt9 libcpp-httplib0.11 libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 \
      libtorch1.13 \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/bin/rackscan-navigation /usr/local/bin/rackscan-navigation
# The shipped exploration policy is found through a path compiled into the binary (the build stage's source tree).
COPY --from=build /src/services/navigation/explore/policy /src/services/navigation/explore/policy
COPY --from=build /src/deploy/config/navigation.pbtxt /etc/rackscan/navigation.pbtxt
RUN ! ldd /usr/local/bin/rackscan-navigation | grep 'not found'
USER 10001:10001
EXPOSE 50054 9154
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD ["rackscan-probe", "--address", "127.0.0.1:50054"]
ENTRYPOINT ["rackscan-navigation", "--config", "/etc/rackscan/navigation.pbtxt", "--listen", "0.0.0.0:50054", "--metrics", "0.0.0.0:9154"]

########## speech-intent: gRPC 50055, metrics 9155, PocketSphinx en-us model ##########
FROM runtime-base AS speech-intent
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 \
      libspdlog1.10 libfmt9 libcpp-httplib0.11 libpocketsphinx3 libsphinxbase3 pocketsphinx-en-us \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/bin/rackscan-speech-intent /usr/local/bin/rackscan-speech-intent
# The shipped acoustic adaptation is found through a path compiled into the binary (the build stage's source tree).
COPY --from=build /src/services/speech_intent/model /src/services/speech_intent/model
COPY --from=build /src/deploy/config/speech_intent.pbtxt /etc/rackscan/speech_intent.pbtxt
RUN ! ldd /usr/local/bin/rackscan-speech-intent | grep 'not found'
USER 10001:10001
EXPOSE 50055 9155
HEALTHCHECK --interval=10s --timeout=5s --start-period=20s --retries=3 \
  CMD ["rackscan-probe", "--address", "127.0.0.1:50055"]
ENTRYPOINT ["rackscan-speech-intent", "--config", "/etc/rackscan/speech_intent.pbtxt", "--listen", "0.0.0.0:50055", "--metrics", "0.0.0.0:9155"]

########## sim: the simulated AGV (a gRPC client, no server; healthy while its process runs) ##########
FROM runtime-base AS sim
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 \
      libspdlog1.10 libfmt9 libcpp-httplib0.11 libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/bin/rackscan-sim /usr/local/bin/rackscan-sim
RUN ! ldd /usr/local/bin/rackscan-sim | grep 'not found'
USER 10001:10001
HEALTHCHECK --interval=10s --timeout=5s --start-period=10s --retries=3 CMD ["/bin/sh", "-c", "kill -0 1"]
ENTRYPOINT ["rackscan-sim", "--sensing", "sensing:50051", "--navigation", "navigation:50054"]
