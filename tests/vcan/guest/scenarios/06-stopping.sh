# limit: 60
# needs: recorder
# Stopping. (a) SIGTERM after ~2 s of 500 frames/s: a complete, indexed file.
# (b) SIGKILL after ~3 s: the file left behind holds every frame older than the flush
#     interval. A marker frame 0x7FE sent just before the kill dates the kill in candump's log.
vcan_up vcan0
dump_start candump vcan0
rec_start acquire-term --iface vcan0 --out "$OUT/term.mcap" || exit 3
cangen vcan0 -n 1000 -g 2 -I 111 -L 8 -D i
sleep 0.3
rec_stop "$REC" acquire-term
stop "$DUMP"

dump_start candump-kill vcan0
rec_start acquire-kill --iface vcan0 --out "$OUT/kill.mcap" || exit 3
cangen vcan0 -g 2 -I 112 -L 8 -D i &
gen=$!
sleep 3
cansend vcan0 7FE#DEAD
kill -9 "$REC"
note "recorder SIGKILLed"
wait "$REC"
sleep 0.3
kill "$gen"
stop "$DUMP"
