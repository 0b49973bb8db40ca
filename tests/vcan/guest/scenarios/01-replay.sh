# limit: 90
# needs: recorder
# Replay fidelity: canplayer replays the stand's candump log ($IN/stand.log) onto vcan0 while
# the recorder and candump both record it.
[ -s "$IN/stand.log" ] || { note "no stand.log (no data/stand.dbc and no sim)"; exit 2; }
vcan_up vcan0
# The log's interface name (the simulator may write can0); canplayer maps it onto vcan0.
src=$(head -n1 "$IN/stand.log" | cut -d' ' -f2)
# A 2 MiB receive buffer (the kernel doubles it: ~5000 frames) for both readers: the emulated
# CPU is many times slower than a bench PC, and a stall of the recorder longer than the
# default buffer (~280 frames, 0.13 s at 2.2 kframes/s) would drop frames. Drops are what the
# overload scenario tests; this one tests fidelity.
dump_start candump -r 2097152 vcan0
rec_start acquire --iface vcan0 --rcvbuf 2097152 --out "$OUT/rec.mcap" || exit 3
note "canplayer: $(wc -l <"$IN/stand.log") frames from $src"
canplayer -I "$IN/stand.log" "vcan0=$src"
note "canplayer done"
sleep 0.5
rec_stop "$REC" acquire
stop "$DUMP"
