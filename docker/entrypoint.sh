#!/bin/bash
# Entry point of the amsim container image (docker/Dockerfile); runs just as well outside
# Docker (AMSIM_BIN=build/amsim docker/entrypoint.sh). docs/deploy.md documents it.
#
#   entrypoint.sh [serve] [amsim serve flags...]   run the server (the default)
#   entrypoint.sh dds-echo [amsim dds-echo flags...] print DDS samples, same DDS settings
#   entrypoint.sh runs list|show|export|delete ...   read the archive in AMSIM_DATA_DIR
#   entrypoint.sh <other amsim command> [...]        run that amsim command unchanged
#
# Configuration comes from the environment so that compose files and orchestrators set it
# without rewriting the command line:
#   AMSIM_BIN               amsim binary                  (/opt/amsim/bin/amsim)
#   AMSIM_LISTEN            HOST:PORT of the HTTP server  (0.0.0.0:8080)
#   AMSIM_DATA_DIR          run archive directory, must be writable (/var/lib/amsim)
#   AMSIM_WEB_ROOT          dashboard directory           (amsim's default: <bin>/../web)
#   AMSIM_TOKEN             API token                     (none)
#   AMSIM_LOG_LEVEL, AMSIM_LOG_FORMAT                     (amsim's defaults)
#   AMSIM_DDS_DOMAIN        DDS domain id                 (0)
#   AMSIM_NO_DDS=1          do not publish on DDS
#   AMSIM_DDS_PROFILE       a Fast DDS XML profile file to use as is
#   AMSIM_DISCOVERY_SERVER  HOST[:PORT] of a `fastdds discovery` server (port 11811):
#                           a client profile for it is generated (see write_client_profile)
#   AMSIM_DISCOVERY_SERVER_ID  the server's `fastdds discovery -i` id (0)
#   AMSIM_DDS_INTERFACE     IPv4 address DDS is limited to (all interfaces)
# Extra arguments are appended after the ones derived from the environment. amsim serve
# takes the last --listen, --web-root and --data-dir (set the data dir through
# AMSIM_DATA_DIR anyway: that is the one checked here) and refuses other options given
# twice, e.g. --token with AMSIM_TOKEN set.
set -eu
# Profile generation runs in command substitutions: let a failure there stop the script too.
shopt -s inherit_errexit

AMSIM_BIN="${AMSIM_BIN:-/opt/amsim/bin/amsim}"
AMSIM_LISTEN="${AMSIM_LISTEN:-0.0.0.0:8080}"
AMSIM_DATA_DIR="${AMSIM_DATA_DIR:-/var/lib/amsim}"
AMSIM_DDS_DOMAIN="${AMSIM_DDS_DOMAIN:-0}"
AMSIM_DISCOVERY_SERVER_ID="${AMSIM_DISCOVERY_SERVER_ID:-0}"

fail() {
  echo "amsim entrypoint: $*" >&2
  exit 2
}

# The server's archive must be writable by the user the container runs as; say so plainly
# instead of letting SQLite fail later with a less obvious error.
check_data_dir() {
  local dir="$1" probe
  [ -n "$dir" ] || fail "AMSIM_DATA_DIR is empty; set it to a writable directory (the image uses the volume /var/lib/amsim)"
  if [ -e "$dir" ] && [ ! -d "$dir" ]; then
    fail "data directory '$dir' (AMSIM_DATA_DIR) exists but is not a directory"
  fi
  mkdir -p -- "$dir" 2>/dev/null ||
    fail "cannot create the data directory '$dir' (AMSIM_DATA_DIR) as uid $(id -u); mount a volume there that this user may write"
  probe="$(mktemp "$dir/.amsim-write-check.XXXXXX" 2>/dev/null)" ||
    fail "data directory '$dir' (AMSIM_DATA_DIR) is not writable by uid $(id -u) gid $(id -g); chown the volume to this user or run the container with --user matching its owner"
  rm -f -- "$probe"
}

# Prints an IPv4 address for a host name (or the address itself). Fast DDS locators take
# addresses; compose and Kubernetes give the discovery server a name.
resolve_ipv4() {
  local host="$1" address
  if [[ "$host" =~ ^[0-9]+\.[0-9]+\.[0-9]+\.[0-9]+$ ]]; then
    echo "$host"
    return
  fi
  address="$(getent ahostsv4 "$host" 2>/dev/null | awk 'NR == 1 { print $1 }')"
  [ -n "$address" ] || fail "cannot resolve the discovery server host '$host' (AMSIM_DISCOVERY_SERVER) to an IPv4 address"
  echo "$address"
}

# Writes a Fast DDS 2.9 profile that makes every participant of the process a discovery
# CLIENT of one `fastdds discovery` server, and prints the file's path. UDPv4 only: the
# shared-memory transport is useless between containers (separate /dev/shm) and would be
# announced anyway, and it crashes processes with SIGBUS on a small /dev/shm.
write_client_profile() {
  local server="$1" host port address prefix whitelist="" file
  host="${server%:*}"
  port="${server##*:}"
  [ "$host" != "$server" ] || port=11811
  [ -n "$host" ] || fail "AMSIM_DISCOVERY_SERVER must be HOST[:PORT], got '$server'"
  if ! [[ "$port" =~ ^[0-9]{1,5}$ ]] || [ "$port" -lt 1 ] || [ "$port" -gt 65535 ]; then
    fail "AMSIM_DISCOVERY_SERVER port must be 1-65535, got '$port'"
  fi
  if ! [[ "$AMSIM_DISCOVERY_SERVER_ID" =~ ^[0-9]{1,3}$ ]] || [ "$AMSIM_DISCOVERY_SERVER_ID" -gt 255 ]; then
    fail "AMSIM_DISCOVERY_SERVER_ID must be 0-255, got '$AMSIM_DISCOVERY_SERVER_ID'"
  fi
  port=$((10#$port))  # a leading zero would otherwise read as octal
  address="$(resolve_ipv4 "$host")" || exit
  # `fastdds discovery -i N` servers use the GUID prefix 44.53.<N>.5f.45.50.52.4f.53.49.4d.41
  # ("DS", N, "_EPROSIMA"); a client must name the prefix of the server it contacts.
  prefix="$(printf '44.53.%02x.5f.45.50.52.4f.53.49.4d.41' "$((10#$AMSIM_DISCOVERY_SERVER_ID))")"
  if [ -n "${AMSIM_DDS_INTERFACE:-}" ]; then
    [[ "$AMSIM_DDS_INTERFACE" =~ ^[0-9]+\.[0-9]+\.[0-9]+\.[0-9]+$ ]] ||
      fail "AMSIM_DDS_INTERFACE must be an IPv4 address, got '$AMSIM_DDS_INTERFACE'"
    whitelist="<interfaceWhiteList><address>$AMSIM_DDS_INTERFACE</address></interfaceWhiteList>"
  fi
  file="$(mktemp --suffix=.xml "${TMPDIR:-/tmp}/amsim-dds-client.XXXXXX")" ||
    fail "cannot write the DDS client profile in ${TMPDIR:-/tmp} (set TMPDIR to a writable directory)"
  cat >"$file" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated by amsim's docker/entrypoint.sh: a discovery-server client, UDPv4 only. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>amsim_udp</transport_id>
        <type>UDPv4</type>
        $whitelist
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="amsim_discovery_client" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>amsim_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="$prefix">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>$address</address><port>$port</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
EOF
  echo "$file"
}

# Checks the DDS settings and sets dds_profile to the profile file to pass, if any (serve
# takes it as --dds-profile, dds-echo as --profile).
dds_profile=""
configure_dds() {
  [[ "$AMSIM_DDS_DOMAIN" =~ ^[0-9]+$ ]] || fail "AMSIM_DDS_DOMAIN must be a number, got '$AMSIM_DDS_DOMAIN'"
  if [ -n "${AMSIM_DDS_PROFILE:-}" ] && [ -n "${AMSIM_DISCOVERY_SERVER:-}" ]; then
    fail "set AMSIM_DDS_PROFILE or AMSIM_DISCOVERY_SERVER, not both (a profile of your own names its discovery servers itself)"
  fi
  if [ -n "${AMSIM_DDS_PROFILE:-}" ]; then
    [ -r "$AMSIM_DDS_PROFILE" ] || fail "DDS profile '$AMSIM_DDS_PROFILE' (AMSIM_DDS_PROFILE) is not a readable file"
    dds_profile="$AMSIM_DDS_PROFILE"
  elif [ -n "${AMSIM_DISCOVERY_SERVER:-}" ]; then
    dds_profile="$(write_client_profile "$AMSIM_DISCOVERY_SERVER")"
    echo "amsim entrypoint: DDS discovery through $AMSIM_DISCOVERY_SERVER (profile $dds_profile)" >&2
  fi
}

[ -x "$AMSIM_BIN" ] || fail "amsim binary '$AMSIM_BIN' (AMSIM_BIN) is missing or not executable"

command="serve"
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then
  command="$1"
  shift
fi

case "$command" in
  serve)
    check_data_dir "$AMSIM_DATA_DIR"
    args=(serve --listen "$AMSIM_LISTEN" --data-dir "$AMSIM_DATA_DIR")
    [ -z "${AMSIM_WEB_ROOT:-}" ] || args+=(--web-root "$AMSIM_WEB_ROOT")
    [ -z "${AMSIM_TOKEN:-}" ] || args+=(--token "$AMSIM_TOKEN")
    [ -z "${AMSIM_LOG_LEVEL:-}" ] || args+=(--log-level "$AMSIM_LOG_LEVEL")
    [ -z "${AMSIM_LOG_FORMAT:-}" ] || args+=(--log-format "$AMSIM_LOG_FORMAT")
    if [ "${AMSIM_NO_DDS:-0}" = 1 ]; then
      args+=(--no-dds)
    else
      configure_dds
      args+=(--dds-domain "$AMSIM_DDS_DOMAIN")
      [ -z "$dds_profile" ] || args+=(--dds-profile "$dds_profile")
    fi
    # exec: amsim becomes this process (PID 1 in a container) and receives SIGTERM itself.
    exec "$AMSIM_BIN" "${args[@]}" "$@"
    ;;
  dds-echo)
    configure_dds
    args=(dds-echo --domain "$AMSIM_DDS_DOMAIN")
    [ -z "$dds_profile" ] || args+=(--profile "$dds_profile")
    exec "$AMSIM_BIN" "${args[@]}" "$@"
    ;;
  runs)
    # The archive is the volume, not ./data of whatever the working directory is.
    exec "$AMSIM_BIN" runs --data-dir "$AMSIM_DATA_DIR" "$@"
    ;;
  *)
    exec "$AMSIM_BIN" "$command" "$@"
    ;;
esac
