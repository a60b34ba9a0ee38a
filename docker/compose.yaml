# meshd with the web viewer on http://localhost:8080/ and its meshes and job records in a
# named volume (--data-dir), so a restart keeps them:
#   docker compose -f docker/compose.yaml up --build
services:
  meshd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: meshd:latest
    ports:
      - "8080:8080"
    environment:
      MESHD_DATA_DIR: /var/lib/meshd/data
      # MESHD_WORKERS: "4"          # default: the CPU count the container sees
      # MESHD_TOKEN_FILE: /run/secrets/meshd_token
      # the names clients use besides localhost and IP addresses (DNS rebinding guard):
      # MESHD_ALLOWED_HOSTS: "meshd.example.com"
    volumes:
      - meshd-data:/var/lib/meshd/data
    restart: unless-stopped
    # SIGTERM drains: running jobs get up to 30 s, then the answers in flight up to
    # --drain-timeout (30 s)
    stop_grace_period: 70s

volumes:
  meshd-data:
