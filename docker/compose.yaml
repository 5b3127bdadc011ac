# One Veneer server with its store on a named volume. The port is published on the host's
# loopback only; put a TLS proxy or CDN in front for the internet.
#   docker compose -f docker/compose.yaml up --build
#   docker compose -f docker/compose.yaml run --rm veneer build /usr/share/veneer/demo --store /var/lib/veneer/store
services:
  veneer:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: veneer:latest
    ports:
      - "127.0.0.1:8080:8080"
    environment:
      VENEER_TOKEN: ${VENEER_TOKEN:-}   # uploads and deletes need it when set
    volumes:
      - store:/var/lib/veneer/store
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "veneer", "--help"]
      interval: 30s
    stop_signal: SIGTERM
    stop_grace_period: 30s
volumes:
  store:
