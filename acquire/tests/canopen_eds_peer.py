"""The canopen package's reading of EDS/DCF files, as JSON, for acquire/tests/canopen_eds.rs.

Usage: canopen_eds_peer.py FILE NODE_ID
Prints {"objects": {index: {"name", "kind"}}, "entries": [...], "device": {...},
"tpdos": [...]}: every entry the package's object dictionary holds (index, subindex,
name, data type, access, PDO mapping, default, configured value, limits) and every TPDO
map as `node.tpdo.read(from_od=True)` reads it.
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
    objects, entries = {}, []

    def var(v):
        entries.append({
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
    info = d.device_information
    device = {
        "vendor_name": info.vendor_name, "vendor_number": info.vendor_number,
        "product_name": info.product_name, "product_number": info.product_number,
        "revision_number": info.revision_number, "order_code": info.order_code,
    }
    network = canopen.Network()  # never connected: read() only subscribes
    node = network.add_node(node_id, d)
    node.tpdo.read(from_od=True)
    tpdos = []
    for number, m in node.tpdo.map.items():
        tpdos.append({
            "number": number, "cob_id": m.cob_id, "enabled": m.enabled,
            "trans_type": m.trans_type,
            "event_timer": m.event_timer if m.trans_type is not None and m.trans_type >= 254 else None,
            "map": [[v.index, v.subindex, v.length] for v in m.map],
        })
    print(json.dumps({"objects": {str(k): v for k, v in objects.items()}, "entries": entries,
                      "device": device, "tpdos": tpdos}))


main()
