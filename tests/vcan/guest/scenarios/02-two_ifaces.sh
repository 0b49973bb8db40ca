# limit: 60
# needs: recorder
# Two interfaces at once into one file: 300 frames id 0x100 on vcan0, 200 frames id 0x200
# (4 bytes) on vcan1, sent concurrently.
vcan_up vcan0
vcan_up vcan1
dump_start candump vcan0 vcan1
rec_start acquire --iface vcan0 --iface vcan1 --out "$OUT/rec.mcap" || exit 3
cangen vcan0 -n 300 -g 2 -I 100 -L 8 -D i &
g0=$!
cangen vcan1 -n 200 -g 3 -I 200 -L 4 -D i &
g1=$!
wait "$g0"
wait "$g1"
sleep 0.5
rec_stop "$REC" acquire
stop "$DUMP"
