# limit: 60
# needs: recorder
# Live streaming while recording: canplayer replays the stand's log ($IN/stand.log: the
# virtual stand's traffic, pressures at 1 kHz, ~2,200 frames/s) onto vcan0 while the
# recorder records it with `--live 127.0.0.1:8765` and one viewer (busybox nc speaking the
# Foxglove WebSocket protocol, see ws_request) is subscribed to every channel; candump
# beside them counts what was sent.
[ -s "$IN/stand.log" ] || { note "no stand.log"; exit 2; }
has_flag --live || { note "record has no --live"; exit 2; }
vcan_up vcan0
src=$(head -n1 "$IN/stand.log" | cut -d' ' -f2)
PORT=8765
# The receive buffers of the replay scenario (the emulated CPU is slow; see 01-replay.sh).
dump_start candump -r 2097152 vcan0
rec_start acquire --iface vcan0 --rcvbuf 2097152 --live "127.0.0.1:$PORT" --out "$OUT/rec.mcap" || exit 3
wait_line "$OUT/acquire.log" '^live: http' || exit 3
sub_start sub "$PORT" || exit 3
note "canplayer: $(wc -l <"$IN/stand.log") frames from $src, one live viewer"
canplayer -I "$IN/stand.log" "vcan0=$src"
note "canplayer done"
sleep 1
rec_stop "$REC" acquire
sub_stop
stop "$DUMP"
note "viewer got $(wc -c <"$OUT/sub.ws") bytes"
