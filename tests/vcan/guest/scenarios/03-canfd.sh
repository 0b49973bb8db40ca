# limit: 60
# needs: recorder
# CAN FD on a vcan with MTU 72: FD frames with random lengths (up to 64 bytes) and BRS, then
# every frame kind mixed (cangen -m: EFF, FD, BRS, ESI, RTR), recorded and exported back.
vcan_up vcan0 72
dump_start candump vcan0
rec_start acquire --iface vcan0 --out "$OUT/rec.mcap" || exit 3
cangen vcan0 -f -b -n 150 -g 2 -I i -L r -D r
cangen vcan0 -m -n 150 -g 2 -I r -L r -D r
sleep 0.5
rec_stop "$REC" acquire
stop "$DUMP"
