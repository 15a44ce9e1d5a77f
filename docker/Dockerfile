# syntax=docker/dockerfile:1
# amsim container images, built from the repository root:
#   docker build -f docker/Dockerfile -t amsim .                          # the server
#   docker build -f docker/Dockerfile --target discovery -t amsim-discovery .
# docker/compose.yaml builds both; docs/deploy.md explains the settings.

# Behind a TLS-intercepting proxy (a company or lab network), give the build the CA bundle
# that proxy's certificates chain to, as a build secret: apt and npm trust it while the
# build runs, and no layer keeps it (a secret is mounted for one RUN only):
#   docker build --secret id=extra_ca,src=/etc/ssl/certs/ca-certificates.crt -f docker/Dockerfile .
# npm adds it to its own roots (NODE_EXTRA_CA_CERTS); apt uses it instead of the image's
# (Acquire::https::CAInfo, only for https:// sources), so give a whole bundle such as the
# host's. Without the secret nothing changes. docs/deploy.md, Behind a TLS-intercepting proxy.

# --- build: the same scripts as a developer machine (scripts/bootstrap, then cmake) -----
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
# bootstrap needs the CA certificates for npm's HTTPS downloads; it installs the rest
# (compiler, Boost 1.81, Fast DDS, fastddsgen, Node.js and npm) only when missing.
RUN --mount=type=secret,id=extra_ca \
    if [ -s /run/secrets/extra_ca ]; then set -- -o Acquire::https::CAInfo=/run/secrets/extra_ca; fi \
 && apt-get "$@" update -q && apt-get "$@" install -y -q --no-install-recommends ca-certificates
WORKDIR /src
# Dependencies first, so that a source change does not repeat the apt and npm downloads.
# Only web/'s lock file is copied here: bootstrap runs npm ci wherever a lock file exists,
# and the tests' one (tests/server/) is not wanted in an image.
COPY scripts/bootstrap scripts/bootstrap
COPY web/package.json web/package-lock.json web/
# APT_CONFIG and NODE_EXTRA_CA_CERTS reach bootstrap's apt-get and npm for this RUN only;
# the apt configuration file naming the secret is removed before the layer is committed.
RUN --mount=type=secret,id=extra_ca \
    if [ -s /run/secrets/extra_ca ]; then \
      echo 'Acquire::https::CAInfo "/run/secrets/extra_ca";' > /tmp/extra-ca.apt.conf \
      && export APT_CONFIG=/tmp/extra-ca.apt.conf NODE_EXTRA_CA_CERTS=/run/secrets/extra_ca; \
    fi \
 && scripts/bootstrap && rm -rf build/.npm-cache /tmp/extra-ca.apt.conf
COPY . .
# The HTTP server's translation unit alone needs about 1.4 GB to compile: lower the job
# count (--build-arg AMSIM_JOBS=1) on a builder with little memory.
ARG AMSIM_JOBS=
RUN cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DAMSIM_BUILD_TESTS=OFF -DAMSIM_BUILD_BENCH=OFF \
 && cmake --build build -j "${AMSIM_JOBS:-$(nproc)}" --target amsim \
 && docker/stage-web.sh web /stage/web

# --- discovery: a Fast DDS discovery server (`fastdds discovery`) ----------------------
FROM debian:12-slim AS discovery
RUN --mount=type=secret,id=extra_ca \
    if [ -s /run/secrets/extra_ca ]; then set -- -o Acquire::https::CAInfo=/run/secrets/extra_ca; fi \
 && apt-get "$@" update -q \
 && apt-get "$@" install -y -q --no-install-recommends fastdds-tools \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10002 fastdds \
 && useradd --system --uid 10002 --gid 10002 --no-create-home --shell /usr/sbin/nologin fastdds
USER fastdds
EXPOSE 11811/udp
# `fastdds discovery` is a Python wrapper that ignores SIGTERM (docker stop would wait its
# grace period and kill it); on SIGINT it stops the server and exits at once.
STOPSIGNAL SIGINT
ENTRYPOINT ["fastdds", "discovery"]
CMD ["-i", "0", "-p", "11811"]

# --- runtime: the server, its dashboard and nothing to build with ----------------------
FROM debian:12-slim AS runtime
# The shared libraries build/amsim links (ldd + dpkg -S; tests/docker checks the list):
# Fast DDS and Fast CDR (which bring tinyxml2, foonathan-memory, OpenSSL), SQLite for the
# run archive, spdlog (and fmt) for the logs, zstd and zlib for the MCAP export, urdfdom (with
# console_bridge and TinyXML 1) for URDF vehicles; the C++
# runtime is in the base image.
# uid and gid 10001 (docs/deploy.md): fixed, so a bind mount can be chowned to them.
RUN --mount=type=secret,id=extra_ca \
    if [ -s /run/secrets/extra_ca ]; then set -- -o Acquire::https::CAInfo=/run/secrets/extra_ca; fi \
 && apt-get "$@" update -q \
 && apt-get "$@" install -y -q --no-install-recommends libfastrtps2.9 libfastcdr1 libsqlite3-0 libspdlog1.10 libzstd1 zlib1g \
      liburdfdom-model3.0 libconsole-bridge1.0 libtinyxml2.6.2v5 \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 amsim \
 && useradd --system --uid 10001 --gid 10001 --home-dir /var/lib/amsim --no-create-home \
      --shell /usr/sbin/nologin amsim \
 && mkdir -p /var/lib/amsim && chown amsim:amsim /var/lib/amsim
# amsim finds its dashboard at <binary>/../web, so bin/ and web/ sit side by side.
COPY --from=build /src/build/amsim /opt/amsim/bin/amsim
COPY --from=build /stage/web /opt/amsim/web
COPY server/dds/profiles /opt/amsim/share/dds-profiles
COPY docker/entrypoint.sh /opt/amsim/bin/amsim-entrypoint
COPY docker/healthcheck.sh /opt/amsim/bin/amsim-healthcheck
ENV AMSIM_BIN=/opt/amsim/bin/amsim \
    AMSIM_LISTEN=0.0.0.0:8080 \
    AMSIM_DATA_DIR=/var/lib/amsim
# A named volume mounted here starts as a copy of this directory, owned by amsim.
VOLUME /var/lib/amsim
USER amsim
WORKDIR /var/lib/amsim
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=10s --start-period=10s --retries=3 \
  CMD ["/opt/amsim/bin/amsim-healthcheck"]
ENTRYPOINT ["/opt/amsim/bin/amsim-entrypoint"]
