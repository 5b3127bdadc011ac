# Multi-stage build of the veneer binary. The builder installs docker/packages.txt (the same
# list CI installs through scripts/install-deps) and builds; the runtime carries only the shared
# libraries the binary needs.
FROM debian:bookworm AS builder
COPY docker/packages.txt /tmp/packages.txt
RUN apt-get update \
 && grep -v '^\s*#' /tmp/packages.txt | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DVENEER_BUILD_TESTS=OFF -DVENEER_BUILD_BENCHMARKS=OFF \
 && cmake --build /build -j "$(nproc)" --target veneer
# the showroom viewer's JavaScript dependencies (three, draco3d), from the same lock file as CI
RUN apt-get update && apt-get install -y --no-install-recommends nodejs npm && rm -rf /var/lib/apt/lists/* \
 && cd web && npm ci --omit=dev --no-audit --no-fund

FROM debian:bookworm-slim AS runtime
RUN apt-get update \
 && apt-get install -y --no-install-recommends libdraco7 libtinygltf2d libstb0 \
      libcpp-httplib0.11 libssl3 zlib1g libbrotli1 ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --home /var/lib/veneer veneer
COPY --from=builder /build/cli/veneer /usr/local/bin/veneer
COPY --from=builder /src/tests/data/models /usr/share/veneer/demo
COPY --from=builder /src/web /usr/share/veneer/web
USER veneer
RUN veneer --help
EXPOSE 8080
# The store is a volume; the token comes from VENEER_TOKEN or --token-file (never logged).
# Inside a container the server must bind all interfaces; publish the port on the host's
# loopback (compose.yaml) or behind a proxy.
ENTRYPOINT ["veneer"]
CMD ["serve", "--store", "/var/lib/veneer/store", "--host", "0.0.0.0", "--port", "8080", "--web", "/usr/share/veneer/web"]
