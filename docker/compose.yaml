# amsim with a Fast DDS discovery server (docs/deploy.md).
#   docker compose -f docker/compose.yaml up --build           # dashboard on http://localhost:8080
#   docker compose -f docker/compose.yaml --profile echo up    # also print sessions' DDS events
# DDS participants find each other through the discovery server, not multicast. On this
# bridge network they announce container addresses, so DDS data flows between these
# containers (and the host); readers on other machines need host networking
# (docs/deploy.md, "Growing past one machine").
name: amsim

services:
  discovery:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: discovery
    image: amsim-discovery
    # Server id 0 (GUID prefix 44.53.00.5f...), every interface, UDP port 11811.
    command: ["-i", "0", "-p", "11811"]
    init: true
    restart: unless-stopped

  amsim:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: runtime
    image: amsim
    depends_on:
      - discovery
    ports:
      - "${AMSIM_PORT:-8080}:8080"
    environment:
      AMSIM_DISCOVERY_SERVER: "discovery:11811"
      AMSIM_DDS_DOMAIN: "${AMSIM_DDS_DOMAIN:-0}"
      # Empty = no token; set one before exposing the port beyond this machine.
      AMSIM_TOKEN: "${AMSIM_TOKEN:-}"
    volumes:
      - amsim-data:/var/lib/amsim
    # amsim stops its sessions and exits 0 on SIGTERM; init reaps any stray child.
    init: true
    stop_grace_period: 20s
    restart: unless-stopped

  # A DDS reader in its own container, for checking that samples arrive. Same build as
  # amsim (a cache hit), so that compose never tries to pull an image named amsim.
  echo:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: runtime
    image: amsim
    profiles: ["echo"]
    depends_on:
      - discovery
      - amsim
    command: ["dds-echo", "--topic", "session"]
    environment:
      AMSIM_DISCOVERY_SERVER: "discovery:11811"
      AMSIM_DDS_DOMAIN: "${AMSIM_DDS_DOMAIN:-0}"
    init: true

volumes:
  amsim-data:
