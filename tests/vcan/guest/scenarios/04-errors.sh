# limit: 60
# needs: recorder
# Error frames and bus events: 100 data frames, three injected error frames (controller
# rx-warning, bus-off, restarted), vcan0 taken down for 1 s and up again, 100 more frames.
vcan_up vcan0
# candump: all data frames plus every error class; -D: keep running when vcan0 goes down.
dump_start candump -D vcan0,0:0,#FFFFFFFF
rec_start acquire --iface vcan0 --out "$OUT/rec.mcap" || exit 3
cangen vcan0 -n 100 -g 2 -I 101 -L 8 -D i
# CAN_ERR_FLAG (0x20000000) | class; cansend takes an 8-digit id with that flag as an error frame.
cansend vcan0 20000004#0004000000000000 # CAN_ERR_CRTL, data[1] = CAN_ERR_CRTL_RX_WARNING
cansend vcan0 20000040#0000000000000000 # CAN_ERR_BUSOFF
cansend vcan0 20000100#0000000000000000 # CAN_ERR_RESTARTED
sleep 0.3
note "vcan0 down"
ip link set dev vcan0 down
sleep 1
ip link set dev vcan0 up
note "vcan0 up"
sleep 0.5
kill -0 "$REC" && note "recorder alive after down/up" || note "recorder died on down/up"
cangen vcan0 -n 100 -g 2 -I 102 -L 8 -D i
sleep 0.5
rec_stop "$REC" acquire
stop "$DUMP"
