# limit: 40
# needs: recorder
# Triggered recording and SIGHUP on a real bus. (a) canplayer sends a burst of 300
# PressuresBoom frames (0x101, every 4 ms, P_Piston 10 MPa, 20 MPa at k = 100..119 and at
# k = 220) with an unknown id (0x7FF) between them, while `record --trigger 'p_piston > 15MPa'
# --pre 100ms --post 150ms` and candump record it: each span is a file. (b) SIGHUP between two
# bursts of 100 frames: the recorder closes the file and starts the next.
vcan_up vcan0
log="$OUT/burst.log"
: >"$log"
k=0
while [ "$k" -lt 300 ]; do
    p=10000
    if [ "$k" -ge 100 ] && [ "$k" -lt 120 ] || [ "$k" -eq 220 ]; then p=20000; fi
    us=$((k * 4000))
    printf '(%d.%06d) vcan0 101#%02X%02XF401000F0000\n' $((us / 1000000)) $((us % 1000000)) \
        $((p & 255)) $((p >> 8)) >>"$log"
    us=$((us + 2000))
    printf '(%d.%06d) vcan0 7FF#%02X\n' $((us / 1000000)) $((us % 1000000)) $((k & 255)) >>"$log"
    k=$((k + 1))
done
dump_start candump -r 2097152 vcan0
rec_start acquire --iface vcan0 --rcvbuf 2097152 --out "$OUT/trig.mcap" \
    --trigger 'p_piston > 15MPa' --pre 100ms --post 150ms || exit 3
canplayer -I "$log"
sleep 0.3
rec_stop "$REC" acquire
stop "$DUMP"

dump_start candump-hup vcan0
rec_start acquire-hup --iface vcan0 --out "$OUT/hup.mcap" || exit 3
cangen vcan0 -n 100 -g 2 -I 222 -L 8 -D i
sleep 0.3
kill -HUP "$REC"
sleep 0.3
cangen vcan0 -n 100 -g 2 -I 223 -L 8 -D i
sleep 0.3
rec_stop "$REC" acquire-hup
stop "$DUMP"
ls "$OUT"
