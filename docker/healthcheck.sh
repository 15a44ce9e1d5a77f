#!/bin/bash
# Container health check: GET /api/health on the port the entry point listens on
# (AMSIM_LISTEN), with the token if the server requires one (AMSIM_TOKEN). The runtime
# image has no curl or wget, so this speaks HTTP/1.1 over bash's /dev/tcp. Exit 0 = healthy.
set -u

listen="${AMSIM_LISTEN:-0.0.0.0:8080}"
port="${listen##*:}"
host="${listen%:*}"
# A server bound to every interface is reached on loopback; strip IPv6 brackets.
case "$host" in
  "" | 0.0.0.0) host=127.0.0.1 ;;
  "[::]") host=::1 ;;
  \[*\]) host="${host#[}"; host="${host%]}" ;;
esac

auth=""
[ -z "${AMSIM_TOKEN:-}" ] || auth="Authorization: Bearer ${AMSIM_TOKEN}"$'\r\n'

# The braces keep the 2>/dev/null to this line: on a bare exec it would stay in effect.
{ exec 3<>"/dev/tcp/$host/$port"; } 2>/dev/null || {
  echo "unhealthy: nothing accepts connections on $host:$port" >&2
  exit 1
}
printf 'GET /api/health HTTP/1.1\r\nHost: %s\r\n%sConnection: close\r\n\r\n' "$host:$port" "$auth" >&3
# The server closes the connection after the response (Connection: close); the timeout
# bounds a server that accepted but hangs.
response="$(timeout "${AMSIM_HEALTH_TIMEOUT:-5}" cat <&3)"
exec 3<&-

status_line="${response%%$'\r'*}"
case "$status_line" in
  "HTTP/1.1 200"*) ;;
  *) echo "unhealthy: GET /api/health answered '${status_line:-nothing}'" >&2; exit 1 ;;
esac
case "$response" in
  *'"status":"ok"'*) exit 0 ;;
  *) echo "unhealthy: /api/health did not report status ok" >&2; exit 1 ;;
esac
