# lvmagp deployment: the simulated LVM observatory as one process per actor, for `lvmagp run`.
#
#   lvmagp run etc/deploy-sim.yaml [--amqp URL] [--log-dir DIR] [--dry-run]
#
# Each entry of `processes:` is one child of `lvmagp run`, restarted with backoff when it dies,
# its output appended to <log_dir>/<name>.log. Kinds: sim (`lvmagp sim`: every instrument actor
# of its telescopes), guider, pwi, foc, km, fibsel, agcam (`lvmagp actor KIND --telescope T`) and
# echo (`lvmagp actor echo --name N`); `args: [...]` appends arguments verbatim. Two entries may
# not serve the same actor name. An unknown key or kind is an error naming the file, the line
# and the key, before anything starts. Reference: README.md, "run"; apps/lvmagp/deploy.hpp.

# The RabbitMQ every child connects to; --amqp overrides it, LVMAGP_AMQP_URL is the fallback.
broker: amqp://guest:guest@localhost:5672/

# The observatory YAML each child (but echo) gets as --config, relative to the working directory.
config: etc/lvm.yaml

# Where the per-actor logs go (default ./lvmagp-logs); --log-dir overrides it.
log_dir: lvmagp-logs

# The wait before a dead child is started again: initial_s, times factor for each further
# failure in a row, at most max_s; back to initial_s after a child has run reset_after_s.
# A child exiting with status 1 (its actor name is taken) or 2 (bad arguments) give_up_after
# times in a row is not started again.
restart: {initial_s: 1, max_s: 60, factor: 2, reset_after_s: 60, give_up_after: 3}

# The commands `lvmagp run --faults` runs for a broker-restart fault, each to its end (the start
# returning once the broker answers); without them a broker-restart is refused. E.g.
# broker_control: {stop: [systemctl, stop, rabbitmq-server], start: [systemctl, start, rabbitmq-server]}

processes:
  # lvm.<tel>.pwi, .foc, .km, .agcam and lvm.spec.fibsel over one simulated sky, in real time
  # (the guiders run on the real clock); the agcam frames go to data_dir, where the guiders read
  # them, so both must see one file system.
  - {kind: sim, telescopes: [sci, skye, skyw, spec], speed: 1, world: lco, seed: 1,
     data_dir: /tmp/lvmagp-frames}
  # One guider per telescope (lvm.<tel>.guider), each driving its instrument actors over the
  # broker. They plate-solve with the simulated sky's survey of the fields to be observed, as
  # with a Gaia extract on the real sky; write it first, e.g.
  #   lvmagp catalog simulate --cone 110,-40,5 --cone 150,-30,5 -o /tmp/lvmagp-sky.fits
  - {kind: guider, telescope: sci, args: [--catalog, /tmp/lvmagp-sky.fits]}
  - {kind: guider, telescope: skye, args: [--catalog, /tmp/lvmagp-sky.fits]}
  - {kind: guider, telescope: skyw, args: [--catalog, /tmp/lvmagp-sky.fits]}
  - {kind: guider, telescope: spec, args: [--catalog, /tmp/lvmagp-sky.fits]}
