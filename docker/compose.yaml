# docker compose -f docker/compose.yaml up -d --build   (docs/deploy.md)
# The port is published on loopback only: TLS and the lab network go through the reverse
# proxy (docker/nginx.conf) on the host.
services:
  magalignd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: magalign:latest
    restart: unless-stopped
    # SIGTERM: running jobs checkpoint and go back to the queue before it exits.
    stop_grace_period: 60s
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - magalign-data:/var/lib/magalign
    healthcheck:
      # bash alone (no curl in the slim image): GET /api/v1/health, which needs no token.
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /api/v1/health HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q '\"status\":\"ok\"' <&3"]
      interval: 30s
      timeout: 5s
      start_period: 10s
      retries: 3

volumes:
  magalign-data:
