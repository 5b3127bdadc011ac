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

FROM debian:bookworm-slim AS runtime
RUN apt-get update \
 && apt-get install -y --no-install-recommends libdraco7 libtinygltf2d libstb0 \
      libcpp-httplib0.11 libssl3 zlib1g libbrotli1 ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --home /var/lib/veneer veneer
COPY --from=builder /build/cli/veneer /usr/local/bin/veneer
COPY --from=builder /src/tests/data/models /usr/share/veneer/demo
USER veneer
RUN veneer --help
ENTRYPOINT ["veneer"]
CMD ["--help"]
