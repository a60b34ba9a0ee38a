# meshd with the web viewer on http://localhost:8080/ and its meshes and job records in a
# named volume (--data-dir), so a restart keeps them:
#   docker compose -f docker/compose.yaml up --build
# The cluster (docs/cluster.md): PostgreSQL, three replicas and haproxy on
# http://localhost:8090/ (profile "cluster"; naming lb starts it with what it depends on):
#   docker compose -f docker/compose.yaml --profile cluster up --build lb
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

  # ---- the cluster profile ----
  db:
    profiles: [cluster]
    build:
      context: cluster
      dockerfile: db.Dockerfile
    image: meshd-db:latest
    volumes:
      - meshd-db:/var/lib/postgresql/data
    restart: unless-stopped

  meshd-1: &replica
    profiles: [cluster]
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: meshd:latest
    environment:
      MESHD_DATABASE: postgresql://meshd@db:5432/meshd
      MESHD_LEASE: "10"             # a lost replica's jobs run elsewhere within ~11 s
      # behind haproxy every client has its address: no per-address connection limit
      MESHD_MAX_CLIENT_CONNECTIONS: "0"
      MESHD_ALLOWED_HOSTS: "*"
    depends_on:
      db:
        condition: service_healthy
    restart: unless-stopped
    stop_grace_period: 70s
  meshd-2: *replica
  meshd-3: *replica

  lb:
    profiles: [cluster]
    build:
      context: cluster
      dockerfile: lb.Dockerfile
    image: meshd-lb:latest
    ports:
      - "8090:8080"
    depends_on: [meshd-1, meshd-2, meshd-3]
    restart: unless-stopped

volumes:
  meshd-data:
  meshd-db:
