#!/bin/bash
# A private, throwaway RabbitMQ node for tests and benchmarks: loopback only, no systemd, every
# file under DIR, its own node name, AMQP port, Erlang distribution port and epmd port, so runs
# never share or disturb a broker. Adapted from /work/shared/scripts/rabbitmq-local.sh.
#   rabbitmq.sh available                          exit 0 if rabbitmq-server is installed
#   rabbitmq.sh start DIR AMQP DIST EPMD [WATCH]   start (or restart in the same DIR); returns
#                                                  when the node answers AMQP (<= 60 s); with
#                                                  WATCH, a watchdog stops the node if that
#                                                  process dies (a crashed test leaks nothing)
#   rabbitmq.sh stop DIR                           graceful stop (TERM), KILL after 20 s
#   rabbitmq.sh free-ports                         three free loopback ports: AMQP DIST EPMD
# The node and epmd run in their own sessions; stop kills only the processes it recorded.
set -u
SERVER=/usr/lib/rabbitmq/bin/rabbitmq-server
SELF=$(readlink -f "$0")

cmd=${1:-}
case "$cmd" in
available)
  [ -x "$SERVER" ] && command -v epmd >/dev/null 2>&1 && [ -x /usr/bin/python3 ]
  exit $?
  ;;
start)
  DIR=$2 PORT=$3 DIST=$4 EPMD=$5 WATCH=${6:-}
  mkdir -p "$DIR/mnesia" "$DIR/log" "$DIR/home"
  export RABBITMQ_NODENAME="lvmagp$PORT@localhost"
  export RABBITMQ_NODE_IP_ADDRESS=127.0.0.1
  export RABBITMQ_NODE_PORT=$PORT
  export RABBITMQ_DIST_PORT=$DIST
  export RABBITMQ_MNESIA_BASE=$DIR/mnesia
  export RABBITMQ_LOG_BASE=$DIR/log
  export RABBITMQ_LOGS=$DIR/log/rabbit.log
  export RABBITMQ_PID_FILE=$DIR/rabbit.pid
  export RABBITMQ_ENABLED_PLUGINS_FILE=$DIR/enabled_plugins
  export RABBITMQ_CONFIG_FILE=$DIR/rabbitmq
  export RABBITMQ_CONF_ENV_FILE=$DIR/rabbitmq-env.conf
  export ERL_EPMD_ADDRESS=127.0.0.1
  export ERL_EPMD_PORT=$EPMD
  export RABBITMQ_SERVER_ADDITIONAL_ERL_ARGS="-kernel inet_dist_use_interface {127,0,0,1}"
  export HOME=$DIR/home  # private .erlang.cookie
  echo '[].' > "$RABBITMQ_ENABLED_PLUGINS_FILE"
  : > "$RABBITMQ_CONF_ENV_FILE"
  cat > "$DIR/rabbitmq.conf" <<CONF
listeners.tcp.default = 127.0.0.1:$PORT
loopback_users.guest = true
CONF
  if [ ! -s "$DIR/epmd.pid" ] || ! kill -0 "$(cat "$DIR/epmd.pid")" 2>/dev/null; then
    setsid epmd -port "$EPMD" -address 127.0.0.1 > "$DIR/epmd.log" 2>&1 < /dev/null &
    echo $! > "$DIR/epmd.pid"
  fi
  # Call the real script: /usr/sbin/rabbitmq-server su's to user rabbitmq. setsid: own group.
  setsid "$SERVER" >> "$DIR/stdout.log" 2>&1 < /dev/null &
  pid=$!
  echo $pid > "$DIR/server.pid"
  touch "$DIR/running"
  if [ -n "$WATCH" ]; then
    setsid bash -c "while kill -0 $WATCH 2>/dev/null && [ -e '$DIR/running' ]; do sleep 0.5; done;
                    [ -e '$DIR/running' ] && '$SELF' stop '$DIR'" > /dev/null 2>&1 < /dev/null &
  fi
  # Ready = the node answers an AMQP 0-9-1 protocol header with connection.start (frame type 1).
  for _ in $(seq 1 600); do
    if /usr/bin/python3 - "$PORT" <<'PY' 2>/dev/null; then exit 0; fi
import socket, sys
s = socket.create_connection(("127.0.0.1", int(sys.argv[1])), timeout=0.5)
s.settimeout(0.5)
s.sendall(b"AMQP\x00\x00\x09\x01")
sys.exit(0 if s.recv(7)[:1] == b"\x01" else 1)
PY
    if ! kill -0 $pid 2>/dev/null; then
      echo "rabbitmq-server exited during start; log tail:" >&2
      tail -20 "$DIR/stdout.log" >&2
      exit 1
    fi
    sleep 0.1
  done
  echo "rabbitmq-server not ready on port $PORT after 60 s (see $DIR)" >&2
  exit 1
  ;;
stop)
  DIR=$2
  rm -f "$DIR/running"
  if [ -s "$DIR/server.pid" ]; then
    pid=$(cat "$DIR/server.pid")
    # TERM to the session: the sh wrapper forwards it and beam.smp shuts down gracefully.
    kill -TERM -- "-$pid" 2>/dev/null || kill -TERM "$pid" 2>/dev/null
    for _ in $(seq 1 200); do
      kill -0 -- "-$pid" 2>/dev/null || break
      sleep 0.1
    done
    kill -KILL -- "-$pid" 2>/dev/null
    rm -f "$DIR/server.pid"
  fi
  exit 0
  ;;
free-ports)
  /usr/bin/python3 -c '
import socket
socks = [socket.socket() for _ in range(3)]
for s in socks: s.bind(("127.0.0.1", 0))
print(*[s.getsockname()[1] for s in socks])'
  exit $?
  ;;
stop-epmd)
  DIR=$2
  if [ -s "$DIR/epmd.pid" ]; then
    kill "$(cat "$DIR/epmd.pid")" 2>/dev/null
    rm -f "$DIR/epmd.pid"
  fi
  exit 0
  ;;
*)
  echo "usage: $0 available | start DIR AMQP DIST EPMD [WATCH_PID] | stop DIR | stop-epmd DIR | free-ports" >&2
  exit 2
  ;;
esac
