# potamoi images, all on Debian 12 (bookworm), the distribution scripts/setup targets.
#
#   docker build -t potamoi-server .                  # default (last) stage: the daemon
#   docker build -t potamoi-client --target client .  # the command-line client
#
# Stages:
#   build    installs every package of scripts/setup, builds potamoi-server and
#            potamoi-client (Release, tests and benchmarks off) and stages them in /out
#   runtime  the shared libraries both binaries need, and the non-root user
#   client   potamoi-client
#   server   potamoi-server + models/potamoi-nano.safetensors (the default final stage)
#
# Build arguments:
#   POTAMOI_NATIVE=ON   -march=native for the build machine's CPU (default OFF: portable)
#   REQUIRE_MODEL=false build the server image even when models/potamoi-nano.safetensors
#                       is missing; mount a model at /opt/potamoi/models at run time
# docs/deploy.md explains running the images and the Kubernetes manifests.

ARG DEBIAN_IMAGE=debian:bookworm-slim

# --------------------------------------------------------------------------- build
FROM ${DEBIAN_IMAGE} AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src

# The package layer depends on scripts/setup alone, so source edits reuse it. policy-rc.d
# keeps package scripts from starting services (scripts/setup installs prometheus).
COPY scripts/setup scripts/setup
RUN printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d && chmod 0755 /usr/sbin/policy-rc.d \
 && bash scripts/setup && rm -rf /var/lib/apt/lists/*

COPY . .
ARG POTAMOI_NATIVE=OFF
RUN cmake -S . -B /build -G Ninja \
        -DCMAKE_BUILD_TYPE=Release \
        -DBUILD_TESTING=OFF \
        -DPOTAMOI_BUILD_BENCHMARKS=OFF \
        -DPOTAMOI_NATIVE=${POTAMOI_NATIVE} \
 && cmake --build /build --target potamoi-server potamoi-client potamoi_spm \
 && install -D -s -m 0755 /build/server/potamoi-server /out/bin/potamoi-server \
 && install -D -s -m 0644 /build/lib/potamoi/libpotamoi_spm.so /out/lib/potamoi/libpotamoi_spm.so \
 && install -D -s -m 0755 /build/client/potamoi-client /out/bin/potamoi-client \
 && install -D -m 0755 deploy/docker/healthcheck /out/bin/potamoi-healthcheck

# The model is trained separately (scripts/train-default) and may not be in the context.
ARG REQUIRE_MODEL=true
RUN mkdir -p /out/models \
 && if [ -f models/potamoi-nano.safetensors ]; then \
        cp models/potamoi-nano.safetensors /out/models/; \
    elif [ "${REQUIRE_MODEL}" = "true" ]; then \
        echo "models/potamoi-nano.safetensors is missing: train/export it first, or build" \
             "with --build-arg REQUIRE_MODEL=false and mount a model at run time" >&2; \
        exit 1; \
    fi

# --------------------------------------------------------------------------- runtime
# The runtime counterparts of scripts/setup's -dev packages that both binaries link
# (gRPC, protobuf, Abseil, OpenCV core/imgproc/imgcodecs), and the unprivileged user.
FROM ${DEBIAN_IMAGE} AS runtime
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends \
        libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 \
        libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 libjpeg62-turbo \
        ca-certificates tini \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 potamoi \
 && useradd --system --uid 10001 --gid potamoi --no-create-home --home-dir /nonexistent \
        --shell /usr/sbin/nologin potamoi
WORKDIR /opt/potamoi

# --------------------------------------------------------------------------- client
FROM runtime AS client
COPY --from=build /out/bin/potamoi-client /usr/local/bin/potamoi-client
USER 10001:10001
ENTRYPOINT ["/usr/bin/tini", "--", "potamoi-client"]
CMD ["--help"]

# --------------------------------------------------------------------------- server
# Last stage, so a plain `docker build .` produces the daemon.
FROM runtime AS server
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends \
        libspdlog1.10 libfmt9 libsentencepiece0 libcivetweb1 \
 && rm -rf /var/lib/apt/lists/*
COPY --from=build /out/bin/potamoi-server /out/bin/potamoi-healthcheck /usr/local/bin/
# The SentencePiece plugin, where the daemon looks first: <bin>/../lib/potamoi/.
COPY --from=build /out/lib/potamoi/ /usr/local/lib/potamoi/
COPY --from=build /out/models/ /opt/potamoi/models/
USER 10001:10001

# gRPC (potamoi.v1.Grounding, grpc.health.v1, reflection) and HTTP /metrics.
EXPOSE 50051 9464

# The client has no health subcommand, so the check reads the metrics port: it passes when
# GET /metrics answers 200 and reports potamoi_model_ready 1, which the daemon sets together
# with the gRPC health status SERVING (after load + warm-up) and clears on drain.
# Kubernetes probes the gRPC health service itself (deploy/k8s/deployment.yaml).
HEALTHCHECK --interval=15s --timeout=5s --start-period=120s --retries=3 \
    CMD ["potamoi-healthcheck", "127.0.0.1:9464"]

# Flags given after the image name (`docker run IMAGE --max-batch-size 4`, Kubernetes
# `args`) are appended and win, since every flag takes its last value. These three flags
# also beat POTAMOI_MODEL/POTAMOI_LISTEN/POTAMOI_METRICS_LISTEN and a --config file.
# SIGTERM drains for --shutdown-grace-ms (default 10 s); tini forwards it and reaps.
ENTRYPOINT ["/usr/bin/tini", "--", "potamoi-server", \
            "--model=/opt/potamoi/models/potamoi-nano.safetensors", \
            "--listen=0.0.0.0:50051", \
            "--metrics-listen=0.0.0.0:9464"]
CMD []
