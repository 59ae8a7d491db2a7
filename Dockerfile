# hetuav-server image: Debian bookworm, multi-stage, slim non-root runtime.
#   podman build --runtime runc --network host --build-arg BASE=localhost/bookworm:base \
#     -t localhost/hetuav .            (scripts/fresh-check's header: a base image without a registry)
#   docker build -t hetuav .          (where debian:bookworm-slim can be pulled)
#   podman run --rm -p 8080:8080 localhost/hetuav
# Configuration: HETUAV_* environment variables (hetuav-server --help). Health: the image's
# HEALTHCHECK runs `hetuav-server --probe /readyz` (no curl needed).
ARG BASE=debian:bookworm-slim

FROM ${BASE} AS build
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update -q && apt-get install -y -q --no-install-recommends \
      g++ cmake ninja-build pkg-config ca-certificates \
      libeigen3-dev coinor-libipopt-dev libblas-dev liblapack-dev libopenblas0-pthread \
      libcpp-httplib-dev libssl-dev libgoogle-perftools-dev \
      nlohmann-json3-dev libspdlog-dev libcli11-dev python3 python3-numpy \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt CMakePresets.json ./
COPY core core
COPY api api
COPY cli cli
COPY server server
COPY client client
COPY bench bench
COPY tests tests
COPY scenarios scenarios
COPY policies policies
COPY scripts scripts
# Portable x86-64 binaries (no -march): the image may run on another CPU than the builder's.
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DHETUAV_BUILD_TESTS=OFF \
      -DHETUAV_NATIVE=OFF -DCMAKE_INSTALL_PREFIX=/opt/hetuav \
    && cmake --build /build --target hetuav-server hetuav \
    && install -D /build/bin/hetuav-server /opt/hetuav/bin/hetuav-server \
    && install -D /build/bin/hetuav /opt/hetuav/bin/hetuav \
    && mkdir -p /opt/hetuav/share/scenarios /opt/hetuav/share/policies \
    && cp scenarios/*.json /opt/hetuav/share/scenarios/ \
    && (cp policies/*.json policies/*.safetensors /opt/hetuav/share/policies/ 2>/dev/null || true) \
    && python3 scripts/py/make_policy.py /opt/hetuav/share/policies demo-random \
         --seed 7 --agents 1 --uavs 4

FROM ${BASE} AS runtime
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update -q && apt-get install -y -q --no-install-recommends \
      coinor-libipopt1v5 libopenblas0-pthread libcpp-httplib0.11 libssl3 libspdlog1.10 libfmt9 \
      libtcmalloc-minimal4 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --no-create-home --shell /usr/sbin/nologin hetuav
COPY --from=build /opt/hetuav /opt/hetuav
ENV PATH=/opt/hetuav/bin:$PATH \
    HETUAV_HOST=0.0.0.0 \
    HETUAV_PORT=8080 \
    HETUAV_POLICIES_DIR=/opt/hetuav/share/policies \
    HETUAV_SCENARIOS_DIR=/opt/hetuav/share/scenarios \
    HETUAV_DRAIN_GRACE_MS=2000 \
    OPENBLAS_NUM_THREADS=1
USER hetuav
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
  CMD ["hetuav-server", "--probe", "/readyz"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["hetuav-server"]
