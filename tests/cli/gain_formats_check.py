#!/usr/bin/env python3
"""Checks that every gain file format of a run carries exactly the values of its gains.json.

usage: gain_formats_check.py DIR PREFIX

DIR holds gains.json, gains.yaml, gains.h (double, symbols PREFIX_*), gains_float.h (float,
symbols PREFIX_f_*) and gains.csv. The mapping from the JSON to each format is written here
again, independently of the exporter (docs/results.md "Gain files"):

- ros2 YAML, read with a YAML parser (PyYAML): the parameters by name, controller_type,
  control_period, schema_version, the fractional / settings / plant blocks as nested maps (an
  array of objects becomes sibling keys KEY_i, an array of numbers one flat list in row-major
  order), plant_hash, and per RBF channel inputs, hidden, centres (row-major), widths, weights;
- C header, compiled as C99 and as C++17 with -Wall -Wextra -Werror in a program that uses
  only some of the constants and prints every one of them: the same names joined by '_';
- CSV: name,value,unit rows; block names joined by '.', array elements as NAME[i].
Every number must be equal exactly (float header: equal to the JSON value rounded to float).
"""
import csv
import json
import os
import struct
import subprocess
import sys

try:
    import yaml  # PyYAML: Debian's python3-yaml (scripts/setup.sh installs it)
except ImportError:
    # A python3 earlier on PATH (a virtualenv, pyenv) without PyYAML: Debian's own has it.
    if sys.executable != "/usr/bin/python3" and os.path.exists("/usr/bin/python3"):
        os.execv("/usr/bin/python3", ["/usr/bin/python3"] + sys.argv)
    raise

DIR, PREFIX = sys.argv[1], sys.argv[2]
gains = json.load(open(os.path.join(DIR, "gains.json")))
checked = {"yaml": 0, "header": 0, "header_float": 0, "csv": 0}


def numeric_array(v):
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        return [v]
    if not isinstance(v, list) or not v:
        return None
    out = []
    for e in v:
        f = numeric_array(e)
        if f is None:
            return None
        out += f
    return out


def leaves(v, path):
    """(path, value) pairs of a block as the text formats write them."""
    if isinstance(v, dict):
        for k, e in v.items():
            yield from leaves(e, path + [k])
    elif isinstance(v, list):
        flat = numeric_array(v)
        if flat is not None:
            yield path, flat
        elif not v:
            yield path, v
        else:
            for i, e in enumerate(v):
                yield from leaves(e, path[:-1] + [f"{path[-1]}_{i}"])
    else:
        yield path, v


def structure():
    for key in ("fractional", "settings"):
        if isinstance(gains.get(key), dict):
            yield from leaves(gains[key], [key])
    yield ["plant_hash"], gains["plant_hash"]
    yield from leaves(gains["plant"], ["plant"])


def same(a, b, what):
    assert type(a) is type(b) or {type(a), type(b)} <= {int, float}, (what, a, b)
    assert a == b, (what, a, b)


# --- ros2 YAML ------------------------------------------------------------------------------
doc = yaml.safe_load(open(os.path.join(DIR, "gains.yaml")))
assert len(doc) == 1, doc.keys()
node = next(iter(doc.values()))["ros__parameters"]
same(node["controller_type"], gains["controller_type"], "controller_type")
same(node["control_period"], gains["control_period"], "control_period")
same(node["schema_version"], gains["schema_version"], "schema_version")
for p in gains["parameters"]:
    same(node[p["name"]], p["value"], p["name"])
    checked["yaml"] += 1
for path, value in structure():
    if value is None or value == []:
        continue  # ROS 2 has no null and no untyped empty array: written as a comment
    got = node
    for k in path:
        got = got[k]
    if isinstance(value, list):
        assert len(got) == len(value), path
        for a, b in zip(got, value):
            same(a, b, path)
    else:
        same(got, value, path)
    checked["yaml"] += 1
for c in gains["rbf"]:
    ch = node["rbf"][c["channel"]]
    same(ch["inputs"], len(c["centres"]), "inputs")
    same(ch["hidden"], len(c["widths"]), "hidden")
    for key, want in (("centres", sum(c["centres"], [])), ("widths", c["widths"]),
                      ("weights", c["weights"])):
        assert ch[key] == want, (c["channel"], key)
        checked["yaml"] += len(want)
assert node.get("rbf", {}).get("channels", []) == [c["channel"] for c in gains["rbf"]]


# --- C header -------------------------------------------------------------------------------
def symbols(prefix):
    """(C name, JSON value or list of values) of every constant of the header."""
    yield f"{prefix}_control_period", gains["control_period"]
    yield f"{prefix}_schema_version", gains["schema_version"]
    for p in gains["parameters"]:
        yield f"{prefix}_{p['name']}", p["value"]
    for path, value in structure():
        if value is None or value == []:
            continue
        name = prefix + "_" + "".join(ch if ch.isalnum() else "_" for ch in "_".join(path))
        yield name, value
    if gains["rbf"]:
        yield f"{prefix}_rbf_channels", len(gains["rbf"])
    for c in gains["rbf"]:
        n = f"{prefix}_rbf_{c['channel']}"
        yield f"{n}_inputs", len(c["centres"])
        yield f"{n}_hidden", len(c["widths"])
        yield f"{n}_centres", sum(c["centres"], [])
        yield f"{n}_widths", c["widths"]
        yield f"{n}_weights", c["weights"]


def printf(name, v, index=""):
    ref = name + index
    if isinstance(v, bool) or isinstance(v, int):
        return f'  printf("%s %d\\n", "{ref}", (int){ref});\n'
    if isinstance(v, float):
        return f'  printf("%s %.17g\\n", "{ref}", (double){ref});\n'
    return f'  printf("%s %s\\n", "{ref}", {ref});\n'


def check_header(header, prefix, single):
    consts = list(symbols(prefix))
    body = ""
    for name, v in consts:
        if isinstance(v, list):
            for i, e in enumerate(v):
                body += printf(name, e, f"[{i}]")
        else:
            body += printf(name, v)
    prog = os.path.join(DIR, f"print_{prefix}.c")
    with open(prog, "w") as f:
        f.write(f'#include <stdio.h>\n#include "{header}"\n#include "{header}"\n'
                f"int main(void) {{\n{body}  return 0;\n}}\n")
    # A consumer that uses one constant only must compile warning-free as well.
    one = os.path.join(DIR, f"one_{prefix}.c")
    with open(one, "w") as f:
        f.write(f'#include "{header}"\nint main(void) {{ return {prefix}_control_period > 0 ? 0 : 1; }}\n')
    exe = os.path.join(DIR, f"print_{prefix}")
    for cmd in (["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", exe, prog],
                ["c++", "-std=c++17", "-Wall", "-Wextra", "-Werror", "-x", "c++", "-o",
                 exe + "_cpp", prog],
                ["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", exe + "_one", one],
                ["c++", "-std=c++17", "-Wall", "-Wextra", "-Werror", "-x", "c++", "-o",
                 exe + "_one_cpp", one]):
        subprocess.run(cmd, check=True, cwd=DIR)
    outputs = [subprocess.run([e], check=True, capture_output=True, text=True).stdout
               for e in (exe, exe + "_cpp")]
    assert outputs[0] == outputs[1], "C and C++ print different values"
    got = dict(line.split(" ", 1) for line in outputs[0].splitlines())
    n = 0
    for name, v in consts:
        for i, e in (enumerate(v) if isinstance(v, list) else [(None, v)]):
            ref = name if i is None else f"{name}[{i}]"
            text = got[ref]
            if isinstance(e, bool):
                assert int(text) == int(e), (ref, text, e)
            elif isinstance(e, int):
                assert int(text) == e, (ref, text, e)
            elif isinstance(e, float):
                want = struct.unpack("f", struct.pack("f", e))[0] if single else e
                assert float(text) == want, (ref, text, want)
            else:
                assert text == e, (ref, text, e)
            n += 1
    return n


checked["header"] = check_header("gains.h", PREFIX, False)
checked["header_float"] = check_header("gains_float.h", PREFIX + "_f", True)

# --- CSV ------------------------------------------------------------------------------------
rows = list(csv.reader(open(os.path.join(DIR, "gains.csv"))))
assert rows[0] == ["name", "value", "unit"], rows[0]
table = {r[0]: r[1] for r in rows[1:]}
assert len(table) == len(rows) - 1, "a name is given twice"


def csv_same(name, v):
    text = table[name]
    if isinstance(v, bool):
        assert text == ("true" if v else "false"), (name, text)
    elif isinstance(v, (int, float)):
        assert float(text) == v, (name, text, v)
    else:
        assert text == v, (name, text, v)
    checked["csv"] += 1


for p in gains["parameters"]:
    csv_same(p["name"], p["value"])
csv_same("schema_version", gains["schema_version"])
csv_same("controller_type", gains["controller_type"])
csv_same("control_period", gains["control_period"])
for path, value in structure():
    name = ".".join(path)
    if isinstance(value, list):
        for i, e in enumerate(value):
            csv_same(f"{name}[{i}]", e)
    elif value is None:
        assert table[name] == "null", name
    else:
        csv_same(name, value)
for c in gains["rbf"]:
    for key, want in (("centres", sum(c["centres"], [])), ("widths", c["widths"]),
                      ("weights", c["weights"])):
        for i, e in enumerate(want):
            csv_same(f"rbf.{c['channel']}.{key}[{i}]", e)
assert checked["csv"] == len(table), (checked["csv"], len(table))  # nothing else in the CSV

print(json.dumps(checked))
