#!/usr/bin/env python3
"""Generates lcm-types/src/ros1/generated.rs from the vendored ROS 1 .msg files in ros1/msg/.

Regenerate after changing or adding a .msg file (stdlib only, no ROS needed):

    python3 lcm-types/ros1/gen_ros1.py            # rewrites src/ros1/generated.rs
    python3 lcm-types/ros1/gen_ros1.py --check    # exits 1 if the committed file is stale

The .msg files are verbatim copies of Debian bookworm's (`/usr/share/<pkg>/msg/`, ros-*-msgs
1.13.1 / std_msgs 0.5.13). This script implements the two genmsg algorithms ROS itself uses:

* md5sum (genmsg.gentools.compute_md5_text): comments and blank lines dropped, constants first
  ("type NAME=value"), then fields; a field of message type is written as "<md5 of that type> name"
  (array brackets dropped), a builtin field as "type name"; the md5 of that text.
* full definition (genmsg.gentools.compute_full_text): the raw .msg text, then for each
  dependency (depth-first, first occurrence) a line of 80 '=', "MSG: pkg/Type" and its raw text;
  the final newline removed. This is what ROS sends in the `message_definition` connection header
  and what MCAP `ros1msg` schemas hold.

Tests (lcm-types/tests, tests/python/test_ros_types.py) check both against genpy / `rosmsg md5`.
"""

import hashlib
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
MSG_DIR = HERE / "msg"
OUT = HERE.parent / "src" / "ros1" / "generated.rs"

PRIMITIVES = {
    "bool": "bool",
    "int8": "i8",
    "byte": "i8",
    "uint8": "u8",
    "char": "u8",
    "int16": "i16",
    "uint16": "u16",
    "int32": "i32",
    "uint32": "u32",
    "int64": "i64",
    "uint64": "u64",
    "float32": "f32",
    "float64": "f64",
    "string": "::std::string::String",
    "time": "Time",
    "duration": "Duration",
}
RUST_KEYWORDS = {"type", "match", "ref", "mod", "move", "fn", "self", "loop", "use", "box"}


class Spec:
    def __init__(self, pkg, name, text):
        self.pkg, self.name, self.text = pkg, name, text
        self.full = f"{pkg}/{name}"
        self.constants = []  # (type, name, value_text)
        self.fields = []  # (full_type_with_array, base_type, array (None | -1 | N), name)
        for line in text.split("\n"):
            clean = line.split("#")[0].strip()
            if not clean:
                continue
            if "=" in clean:
                parts = [p for p in clean.split(" ") if p]
                ctype = parts[0]
                if ctype == "string":
                    idx = line.find("=")
                    cname = line[line.find(" ") + 1 : idx].strip()
                    cval = line[idx + 1 :]
                else:
                    cname, cval = [x.strip() for x in " ".join(parts[1:]).split("=")]
                self.constants.append((ctype, cname, cval.strip()))
                continue
            ftype, fname = [p for p in clean.split(" ") if p]
            base, array = ftype, None
            if "[" in ftype:
                base = ftype[: ftype.index("[")]
                n = ftype[ftype.index("[") + 1 : -1]
                array = int(n) if n else -1
            if base == "Header":
                base = "std_msgs/Header"
            elif base not in PRIMITIVES and "/" not in base:
                base = f"{pkg}/{base}"
            suffix = "" if array is None else ("[]" if array == -1 else f"[{array}]")
            self.fields.append((base + suffix, base, array, fname))

    def deps(self):
        return [b for (_, b, _, _) in self.fields if b not in PRIMITIVES]


def load_specs():
    specs = {}
    for path in sorted(MSG_DIR.glob("*/*.msg")):
        s = Spec(path.parent.name, path.stem, path.read_text())
        specs[s.full] = s
    return specs


def md5_text(specs, spec):
    lines = [f"{t} {n}={v}" for (t, n, v) in spec.constants]
    for full_type, base, _array, name in spec.fields:
        if base in PRIMITIVES:
            lines.append(f"{full_type} {name}")
        else:
            lines.append(f"{md5sum(specs, specs[base])} {name}")
    return "\n".join(lines).strip()


def md5sum(specs, spec):
    return hashlib.md5(md5_text(specs, spec).encode()).hexdigest()


def all_deps(specs, spec):
    out = []
    for d in spec.deps():
        out.append(d)
        out.extend(all_deps(specs, specs[d]))
    unique = []
    for d in out:
        if d not in unique:
            unique.append(d)
    return unique


def full_text(specs, spec):
    buf = spec.text + "\n"
    for d in all_deps(specs, spec):
        buf += "=" * 80 + "\n" + f"MSG: {d}\n" + specs[d].text + "\n"
    return buf[:-1]


def rust_name(full):
    pkg, name = full.split("/")
    return f"super::{pkg}::{name}"


def field_ident(name):
    ident = name.lower() if name.isupper() else name
    return f"r#{ident}" if ident in RUST_KEYWORDS else ident


def rust_type(base, array):
    elem = PRIMITIVES.get(base) or rust_name(base)
    if array is None:
        return elem
    if array == -1:
        return f"::std::vec::Vec<{elem}>"
    return f"[{elem}; {array}]"


def const_value(ctype, value):
    if ctype == "string":
        return "&str", '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if ctype == "bool":
        return "bool", "true" if value.strip() not in ("0", "False", "false") else "false"
    t = PRIMITIVES[ctype]
    if t.startswith("f") and "." not in value and "e" not in value.lower():
        value += ".0"
    return t, value


def rust_literal(text):
    hashes = "#"
    while f'"{hashes}' in text:
        hashes += "#"
    return f'r{hashes}"{text}"{hashes}'


def default_expr(base, array):
    if array is not None and array >= 0:
        inner = default_expr(base, None)
        return f"[{inner}; {array}]"
    return "::core::default::Default::default()"


def gen_struct(specs, spec):
    out = []
    doc_first = next(
        (l.lstrip("# ").strip() for l in spec.text.split("\n") if l.startswith("#") and l.strip("# ")),
        "",
    )
    out.append(f"/// ROS 1 `{spec.full}`.")
    if doc_first:
        out.append("///")
        out.append(f"/// {doc_first}")
    out.append("#[derive(Debug, Clone, PartialEq)]")
    out.append(f"pub struct {spec.name} {{")
    for full_type, base, array, name in spec.fields:
        out.append(f"    /// `{full_type} {name}`")
        out.append(f"    pub {field_ident(name)}: {rust_type(base, array)},")
    out.append("}")
    out.append("")
    out.append(f"impl {spec.name} {{")
    out.append(f'    /// ROS type name.\n    pub const ROS_TYPE: &\'static str = "{spec.full}";')
    out.append(f'    /// md5sum as genmsg computes it.\n    pub const MD5SUM: &\'static str = "{md5sum(specs, spec)}";')
    out.append(
        "    /// Full concatenated definition (the `message_definition` connection header).\n"
        f"    pub const DEFINITION: &'static str = {rust_literal(full_text(specs, spec))};"
    )
    for ctype, cname, cval in spec.constants:
        t, v = const_value(ctype, cval)
        out.append(f"    /// `{ctype} {cname}={cval}`")
        out.append(f"    pub const {cname}: {t} = {v};")
    out.append("}")
    out.append("")
    out.append(f"impl ::core::default::Default for {spec.name} {{")
    out.append("    fn default() -> Self {")
    out.append("        Self {")
    for _full_type, base, array, name in spec.fields:
        out.append(f"            {field_ident(name)}: {default_expr(base, array)},")
    out.append("        }")
    out.append("    }")
    out.append("}")
    out.append("")
    idents = [field_ident(n) for (_, _, _, n) in spec.fields]
    min_terms = [f"<{rust_type(b, a)} as Field>::MIN_LEN" for (_, b, a, _) in spec.fields] or ["0"]
    out.append(f"impl Ros1Message for {spec.name} {{")
    out.append("    const ROS_TYPE: &'static str = Self::ROS_TYPE;")
    out.append("    const MD5SUM: &'static str = Self::MD5SUM;")
    out.append("    const DEFINITION: &'static str = Self::DEFINITION;")
    out.append(f"    const MIN_ENCODED_LEN: usize = {' + '.join(min_terms)};")
    out.append("    fn encoded_len(&self) -> usize {")
    out.append("        " + (" + ".join(f"self.{i}.wire_len()" for i in idents) or "0"))
    out.append("    }")
    w = "w" if idents else "_w"
    out.append(f"    fn encode_body(&self, {w}: &mut ::std::vec::Vec<u8>) {{")
    for i in idents:
        out.append(f"        self.{i}.write_to(w);")
    out.append("    }")
    r = "r" if idents else "_r"
    out.append(f"    fn decode_body({r}: &mut Reader<'_>) -> Result<Self, DecodeError> {{")
    out.append("        Ok(Self {")
    for i in idents:
        out.append(f"            {i}: Field::read_from(r)?,")
    out.append("        })")
    out.append("    }")
    out.append("}")
    out.append("")
    return out


def generate():
    specs = load_specs()
    lines = [
        "// @generated by lcm-types/ros1/gen_ros1.py from lcm-types/ros1/msg/*/*.msg. Do not edit:",
        "// change the .msg files or the generator and run `python3 lcm-types/ros1/gen_ros1.py`.",
        "",
    ]
    pkgs = sorted({s.pkg for s in specs.values()})
    for pkg in pkgs:
        lines.append(f"/// ROS 1 package `{pkg}`.")
        lines.append("#[allow(clippy::all)]")
        lines.append(f"pub mod {pkg} {{")
        lines.append("    use crate::ros1::wire::{DecodeError, Field, Reader, Ros1Message};")
        lines.append("    #[allow(unused_imports)]")
        lines.append("    use crate::ros1::wire::{Duration, Time};")
        lines.append("")
        for full in sorted(k for k in specs if k.startswith(pkg + "/")):
            for l in gen_struct(specs, specs[full]):
                lines.append(("    " + l) if l else "")
        while lines[-1] == "":
            lines.pop()
        lines.append("}")
        lines.append("")
    raw = "\n".join(lines)
    # rustfmt keeps `cargo fmt --check` clean on the generated file.
    return subprocess.run(
        ["rustfmt", "--edition", "2024", "--emit", "stdout", "--quiet"],
        input=raw, capture_output=True, text=True, check=True,
    ).stdout


def main():
    text = generate()
    if "--check" in sys.argv:
        if not OUT.exists() or OUT.read_text() != text:
            print(f"{OUT} is stale: run python3 {pathlib.Path(__file__).name}", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
