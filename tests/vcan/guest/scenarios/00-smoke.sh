# limit: 30
# can-utils only: 200 frames from cangen on vcan0 are all seen by candump -l.
vcan_up vcan0
cd "$OUT"
candump -l vcan0 &
dump=$!
sleep 0.5
cangen vcan0 -n 200 -g 1 -I 123 -L 8 -D i
sleep 0.5
stop "$dump"
mv candump-*.log candump.log
note "candump lines: $(wc -l <candump.log)"
