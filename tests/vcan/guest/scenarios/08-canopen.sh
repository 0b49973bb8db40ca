# limit: 90
# needs: recorder
# CANopen: the virtual CANopen stand (`sim --protocol canopen --iface vcan0`: node 5 and 6 of
# $IN/stand-canopen.toml, emulated CiA 404 transmitters) runs in real time on vcan0; the
# recorder (`record --stand stand-canopen.toml`) is their master: it reads them by SDO, starts
# them (NMT) and records their TPDOs. Node 6 loses power from 3.5 to 4.5 s of run time (the
# recorder must notice and start it again), p_rod has a sensor fault from 5.0 to 5.5 s
# (EMCY). candump beside them sees the whole conversation.
[ -s "$IN/stand-canopen.toml" ] && [ -s "$IN/canopen-lift.toml" ] || {
    note "no stand-canopen.toml / canopen-lift.toml in $IN"
    exit 2
}
hydrobench-acquire sim --help 2>&1 | grep -q -- --protocol || {
    note "sim has no --protocol"
    exit 2
}
vcan_up vcan0
dump_start candump -r 2097152 vcan0
note "sim --protocol canopen --iface vcan0"
hydrobench-acquire sim --protocol canopen --iface vcan0 --stand "$IN/stand-canopen.toml" \
    --scenario "$IN/canopen-lift.toml" --plant model --noise-mpa 0 \
    --node-outage 6:3.5..4.5 --fault p_rod:5.0..5.5 >"$OUT/sim.log" 2>&1 &
SIM=$!
# The transmitters are up (pre-operational, heartbeats) once the sim says so; the run's
# t = 0 is 0.5 s later, the outage 4 s later: time for the recorder to start and read them.
wait_line "$OUT/sim.log" 'in real time' 300 || exit 3
rec_start acquire --iface vcan0 --rcvbuf 2097152 --stand "$IN/stand-canopen.toml" \
    --out "$OUT/rec.mcap" || exit 3
wait_exit "$SIM" 400
wait "$SIM"
echo "$?" >"$OUT/sim.rc"
note "sim exited $(cat "$OUT/sim.rc")"
sleep 0.5
rec_stop "$REC" acquire
stop "$DUMP"
