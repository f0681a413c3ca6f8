"""Cross-language check against the Python classes lcm-gen 1.3.1 generates (`lcm-gen -p`).

Usage: lcm_interop.py GEN_DIR SCHEMA.json RUST_SAMPLES.json OUT_PY_SAMPLES.json N

1. Every Rust sample (type, hex, value) is decoded by the generated Python class; its fields
   must equal the Rust JSON view exactly, and re-encoding must give the same bytes.
2. N random instances per type are built here with Python's own RNG from the schema, encoded
   by the generated classes, and written out for the Rust side to decode and compare.
"""
import importlib
import json
import random
import struct
import sys

gen_dir, schema_path, rust_path, out_path, n_per_type = sys.argv[1:6]
sys.path.insert(0, gen_dir)
schema = json.load(open(schema_path))

INT_BITS = {"int8_t": 8, "int16_t": 16, "int32_t": 32, "int64_t": 64}


def cls(type_name):
    pkg, name = type_name.rsplit(".", 1)
    return getattr(importlib.import_module(f"{pkg}.{name}"), name)


def plain(type_name, members, obj):
    """The generated object as JSON-like data, following the schema (1.3.1's Python emitter
    leaves `map` objects for boolean arrays and bytes for byte arrays)."""
    out = {}
    for m in members:
        out[m["name"]] = plain_value(m["type"], len(m["dims"]), getattr(obj, m["name"]))
    return out


def plain_value(ty, ndim, v):
    if ndim > 0:
        if ty == "byte" and ndim == 1:
            return list(bytearray(v))
        return [plain_value(ty, ndim - 1, x) for x in list(v)]
    if ty in schema:
        return plain(ty, schema[ty], v)
    if ty == "boolean":
        return bool(v)
    return v


def normalise(ty, ndim, v):
    """Make a decoded value re-encodable (lists instead of maps and tuples)."""
    if ndim > 0:
        if ty == "byte" and ndim == 1:
            return bytes(bytearray(v))
        return [normalise(ty, ndim - 1, x) for x in list(v)]
    if ty in schema:
        for m in schema[ty]:
            setattr(v, m["name"], normalise(m["type"], len(m["dims"]), getattr(v, m["name"])))
    return v


def same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        return float(a) == float(b) or (a != a and b != b)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return a == b and type(a) is type(b)


def rand_prim(ty, rng):
    if ty in INT_BITS:
        b = INT_BITS[ty]
        return rng.randrange(-(1 << (b - 1)), 1 << (b - 1))
    if ty == "byte":
        return rng.randrange(256)
    if ty == "boolean":
        return rng.random() < 0.5
    if ty == "double":
        return rng.choice([rng.uniform(-1e3, 1e3), rng.random(), struct.unpack(">d", struct.pack(">d", rng.uniform(-1e300, 1e300)))[0]])
    if ty == "float":
        return struct.unpack(">f", struct.pack(">f", rng.uniform(-1e6, 1e6)))[0]
    if ty == "string":
        return "".join(rng.choice("pyλ ü_\"\\\n🙂") for _ in range(rng.randrange(6)))
    raise ValueError(ty)


def rand_struct(ty, rng, depth):
    obj = cls(ty)()
    members = schema[ty]
    sizes = {d for m in members for d in m["dims"] if isinstance(d, str)}
    vals = {}
    for m in members:
        if m["name"] in sizes:
            vals[m["name"]] = 0 if depth >= 3 else rng.randrange(4)
            setattr(obj, m["name"], vals[m["name"]])
            continue
        dims = [d if isinstance(d, int) else vals[d] for d in m["dims"]]
        setattr(obj, m["name"], rand_array(m["type"], dims, rng, depth))
    return obj


def rand_array(ty, dims, rng, depth):
    if not dims:
        return rand_struct(ty, rng, depth + 1) if ty in schema else rand_prim(ty, rng)
    if ty == "byte" and len(dims) == 1:
        return bytes(rng.randrange(256) for _ in range(dims[0]))
    return [rand_array(ty, dims[1:], rng, depth) for _ in range(dims[0])]


checked = 0
for s in json.load(open(rust_path)):
    ty, data = s["type"], bytes.fromhex(s["hex"])
    obj = normalise(ty, 0, cls(ty).decode(data))
    got = plain(ty, schema[ty], obj)
    if not same(got, s["value"]):
        sys.exit(f"{ty}: Python decoded {got!r}\n  but Rust encoded {s['value']!r}")
    if obj.encode() != data:
        sys.exit(f"{ty}: Python re-encoding differs from the Rust bytes")
    checked += 1

rng = random.Random(20261214)
out = []
for ty in sorted(schema):
    for _ in range(int(n_per_type)):
        obj = rand_struct(ty, rng, 0)
        data = obj.encode()
        out.append({"type": ty, "hex": data.hex(), "value": plain(ty, schema[ty], normalise(ty, 0, cls(ty).decode(data)))})
json.dump(out, open(out_path, "w"))
print(f"python: {checked} Rust samples decoded and re-encoded; {len(out)} Python samples written")
