"""The canopen package's reading of EDS/DCF files, as JSON, for acquire/tests/canopen_eds.rs.

Usage: canopen_eds_peer.py FILE NODE_ID
Prints {"objects": {index: {"name", "kind"}}, "entries": [...], "device": {...},
"tpdos": [...], "unread_tpdos": {number: error}, "on_demand": {index: [...]}}: every
entry the package's object dictionary holds (index, subindex, name, data type, access,
PDO mapping, default, configured value, limits), every TPDO map as
`read(from_od=True)` reads it (or the package's error for a map it cannot read), and
for a CompactSubObj array without a Name section the entries 2..=254 the package makes
when asked.
"""
import json
import sys

import canopen
from canopen import objectdictionary as od


def plain(v):
    if isinstance(v, (bytes, bytearray)):
        return {"bytes": v.hex()}
    return v


def main():
    path, node_id = sys.argv[1], int(sys.argv[2])
    d = canopen.import_od(path, node_id)
    objects, entries, on_demand = {}, [], {}

    def var(v, into=None):
        (entries if into is None else into).append({
            "index": v.index, "sub": v.subindex, "name": v.name,
            "data_type": v.data_type,
            # the package keeps "rwr"/"rww"; CiA 306 reads both as read-write
            "access": {"rwr": "rw", "rww": "rw"}.get(v.access_type, v.access_type),
            "pdo_mappable": bool(v.pdo_mappable),
            "default": plain(v.default), "value": plain(v.value),
            "min": v.min, "max": v.max, "unit": v.unit, "factor": v.factor,
        })

    for obj in d.values():
        if isinstance(obj, od.ODVariable):
            objects[obj.index] = {"name": obj.name, "kind": "var"}
            var(obj)
        else:
            kind = "array" if isinstance(obj, od.ODArray) else "record"
            objects[obj.index] = {"name": obj.name, "kind": kind}
            for sub in obj.values():
                var(sub)
            # a CompactSubObj array without a Name section: the package keeps sub 0 and
            # sub 1 and makes the others when asked (ODArray.__getitem__)
            if kind == "array" and sorted(obj.subindices) == [0, 1]:
                made = on_demand[str(obj.index)] = []
                for k in range(2, 255):
                    var(obj[k], made)
    info = d.device_information
    device = {
        "vendor_name": info.vendor_name, "vendor_number": info.vendor_number,
        "product_name": info.product_name, "product_number": info.product_number,
        "revision_number": info.revision_number, "order_code": info.order_code,
    }
    network = canopen.Network()  # never connected: read() only subscribes
    node = network.add_node(node_id, d)
    tpdos, unread = [], {}
    for number, m in node.tpdo.map.items():
        # one map at a time: the package cannot read a map whose count has no value
        # (it does not read [xxxxValue] sections), and says so by an exception
        try:
            m.read(from_od=True)
        except Exception as e:  # noqa: BLE001 - reported to the Rust side
            unread[str(number)] = "%s: %s" % (type(e).__name__, e)
            continue
        tpdos.append({
            "number": number, "cob_id": m.cob_id, "enabled": m.enabled,
            "trans_type": m.trans_type,
            "event_timer": m.event_timer if m.trans_type is not None and m.trans_type >= 254 else None,
            "map": [[v.index, v.subindex, v.length] for v in m.map],
        })
    print(json.dumps({"objects": {str(k): v for k, v in objects.items()}, "entries": entries,
                      "device": device, "tpdos": tpdos, "unread_tpdos": unread,
                      "on_demand": on_demand}))


main()
