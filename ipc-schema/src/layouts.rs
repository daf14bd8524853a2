//! The message layouts for other languages, generated from this crate's structs: a C header
//! ([`c_header`]) and Python `ctypes` classes ([`python_layouts`]). Every field's offset and
//! every struct's size come from the Rust compiler (`offset_of!`, `size_of`), and both outputs
//! assert them (C: `_Static_assert`; Python: at import), so a compiler or interpreter that lays
//! a struct out differently refuses it. `clients/c/dcmrta_ipc.h` and
//! `clients/python/dcmrta_client/layouts.py` are these outputs, checked by tests in CI (the
//! header is also compiled there with `cc -std=c11 -Wall -Werror`).

use std::fmt::Write as _;
use std::mem::{offset_of, size_of};

use crate::{
    AgentState, BODY_PAUSED, BODY_STALE, Body, GridIndex, MAX_GRID_CELLS, MAX_OPEN_TASKS,
    MAX_ROBOTS, NO_CELL, NO_ROBOT, NO_TASK, SCHEMA_VERSION, SnapshotHeader, TaskEntry,
};

/// One field: its name, C type, array length (1 for a scalar) and offset.
struct Field {
    name: &'static str,
    ctype: &'static str,
    len: usize,
    offset: usize,
}

/// One struct: its C name, Rust type name (iceoryx2's `type_name`), size and fields in order.
struct Struct {
    name: &'static str,
    type_name: &'static str,
    size: usize,
    fields: Vec<Field>,
}

/// `fields!(Type, name: "ctype", arr: "ctype"[N], …)`: the fields of `Type` with offsets from
/// the compiler.
macro_rules! fields {
    ($t:ty, $($f:ident : $c:literal $([$n:expr])?),* $(,)?) => {
        vec![$(Field {
            name: stringify!($f),
            ctype: $c,
            len: 1 $(* $n)?,
            offset: offset_of!($t, $f),
        }),*]
    };
}

/// iceoryx2's type name of `T`.
fn type_name<T: crate::ZeroCopySend>() -> &'static str {
    // SAFETY: `type_name` only returns a static string.
    unsafe { <T as crate::ZeroCopySend>::type_name() }
}

fn structs() -> Vec<Struct> {
    vec![
        Struct {
            name: "dcmrta_agent_state",
            type_name: type_name::<AgentState>(),
            size: size_of::<AgentState>(),
            fields: fields!(AgentState,
                schema_version: "uint32_t", robot_id: "uint32_t", tick: "uint64_t",
                pid: "uint32_t", status: "uint8_t", reserved: "uint8_t"[3],
                cmd_velocity: "float"[2], claim_task: "uint32_t", claim_eta_s: "float",
                claim_tick: "uint64_t", decision_us: "uint32_t", busy_s: "float",
                scenario_digest: "uint64_t", hold_cell: "uint32_t", nav_priority: "uint32_t",
                moves: "uint64_t", run_token: "uint64_t"),
        },
        Struct {
            name: "dcmrta_body",
            type_name: type_name::<Body>(),
            size: size_of::<Body>(),
            fields: fields!(Body,
                id: "uint32_t", status: "uint8_t", flags: "uint8_t", reserved: "uint8_t"[2],
                position: "float"[2], velocity: "float"[2], radius: "float",
                task_id: "uint32_t", claim_task: "uint32_t", claim_eta_s: "float",
                claim_tick: "uint64_t", busy_s: "float", hold_cell: "uint32_t",
                moves: "uint64_t", nav_priority: "uint32_t", next_in_cell: "uint32_t"),
        },
        Struct {
            name: "dcmrta_task_entry",
            type_name: type_name::<TaskEntry>(),
            size: size_of::<TaskEntry>(),
            fields: fields!(TaskEntry,
                id: "uint32_t", reserved: "uint32_t", origin: "float"[2],
                destination: "float"[2], release_s: "float", reserved2: "uint32_t"),
        },
        Struct {
            name: "dcmrta_grid_index",
            type_name: type_name::<GridIndex>(),
            size: size_of::<GridIndex>(),
            fields: fields!(GridIndex,
                origin: "float"[2], cell_size: "float", cols: "uint32_t", rows: "uint32_t",
                reserved: "uint32_t", cell_head: "uint32_t"[MAX_GRID_CELLS]),
        },
        Struct {
            name: "dcmrta_snapshot_header",
            type_name: type_name::<SnapshotHeader>(),
            size: size_of::<SnapshotHeader>(),
            fields: fields!(SnapshotHeader,
                schema_version: "uint32_t", episode: "uint8_t", reserved: "uint8_t"[3],
                tick: "uint64_t", time_s: "double", dt: "float", n_bodies: "uint32_t",
                n_tasks: "uint32_t", world_pid: "uint32_t", scenario_digest: "uint64_t",
                tasks: "struct dcmrta_task_entry"[MAX_OPEN_TASKS],
                grid: "struct dcmrta_grid_index"),
        },
    ]
}

/// The C header of the message layouts (C11: `stdint.h`, `stddef.h`, `_Static_assert`).
pub fn c_header() -> String {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "/* DC-MRTA message layouts, schema version {SCHEMA_VERSION}. Generated from the Rust crate
 * ipc-schema by ipc_schema::c_header() — do not edit; regenerate with
 *   DCMRTA_BLESS=1 cargo test -p ipc-schema checked_in
 * Every struct is what iceoryx2 carries in shared memory (see docs/clients.md): the `state-K`
 * services carry one dcmrta_agent_state per sample; the `snapshot` service carries a
 * dcmrta_snapshot_header as its user header and a slice of dcmrta_body, one per robot. Sizes
 * and offsets are asserted below against the Rust compiler's. */
#ifndef DCMRTA_IPC_H
#define DCMRTA_IPC_H

#include <stddef.h>
#include <stdint.h>

#define DCMRTA_SCHEMA_VERSION {SCHEMA_VERSION}u
#define DCMRTA_MAX_ROBOTS {MAX_ROBOTS}u
#define DCMRTA_MAX_OPEN_TASKS {MAX_OPEN_TASKS}u
#define DCMRTA_MAX_GRID_CELLS {MAX_GRID_CELLS}u
#define DCMRTA_NO_TASK {NO_TASK:#010x}u
#define DCMRTA_NO_ROBOT {NO_ROBOT:#010x}u
#define DCMRTA_NO_CELL {NO_CELL:#010x}u
#define DCMRTA_BODY_STALE {BODY_STALE}u
#define DCMRTA_BODY_PAUSED {BODY_PAUSED}u
"
    );
    for s in structs() {
        let _ = writeln!(h, "/* iceoryx2 type name \"{}\" */", s.type_name);
        let _ = writeln!(h, "struct {} {{", s.name);
        for f in &s.fields {
            if f.len == 1 {
                let _ = writeln!(h, "    {} {};", f.ctype, f.name);
            } else {
                let _ = writeln!(h, "    {} {}[{}];", f.ctype, f.name, f.len);
            }
        }
        let _ = writeln!(h, "}};");
        let _ = writeln!(
            h,
            "_Static_assert(sizeof(struct {}) == {}, \"size of {}\");",
            s.name, s.size, s.name
        );
        for f in &s.fields {
            let _ = writeln!(
                h,
                "_Static_assert(offsetof(struct {}, {}) == {}, \"offset of {}.{}\");",
                s.name, f.name, f.offset, s.name, f.name
            );
        }
        let _ = writeln!(h);
    }
    h.push_str("#endif /* DCMRTA_IPC_H */\n");
    h
}

/// The `ctypes` type of a C type of the table.
fn py_type(ctype: &str) -> String {
    match ctype {
        "uint8_t" => "ctypes.c_uint8".into(),
        "uint32_t" => "ctypes.c_uint32".into(),
        "uint64_t" => "ctypes.c_uint64".into(),
        "float" => "ctypes.c_float".into(),
        "double" => "ctypes.c_double".into(),
        other => py_class(other.trim_start_matches("struct ")),
    }
}

/// The Python class name of a C struct name (`dcmrta_snapshot_header` → `SnapshotHeader`).
fn py_class(c_name: &str) -> String {
    c_name
        .trim_start_matches("dcmrta_")
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect()
}

/// The message layouts as Python `ctypes` structures, each with the `type_name()` the iceoryx2
/// Python binding matches services by.
pub fn python_layouts() -> String {
    let mut p = format!(
        "\"\"\"DC-MRTA message layouts, schema version {SCHEMA_VERSION}, as ctypes structures.

Generated from the Rust crate ipc-schema by ipc_schema::python_layouts(); do not edit. Regenerate
with DCMRTA_BLESS=1 cargo test -p ipc-schema checked_in. Sizes and offsets are checked against the
Rust compiler's at import.
\"\"\"

import ctypes

SCHEMA_VERSION = {SCHEMA_VERSION}
MAX_ROBOTS = {MAX_ROBOTS}
MAX_OPEN_TASKS = {MAX_OPEN_TASKS}
MAX_GRID_CELLS = {MAX_GRID_CELLS}
NO_TASK = {NO_TASK:#010x}
NO_ROBOT = {NO_ROBOT:#010x}
NO_CELL = {NO_CELL:#010x}
BODY_STALE = {BODY_STALE}
BODY_PAUSED = {BODY_PAUSED}
"
    );
    for s in structs() {
        let class = py_class(s.name);
        let _ = write!(
            p,
            "\n\nclass {class}(ctypes.Structure):\n    \"\"\"C `struct {}`.\"\"\"\n\n    _fields_ = [\n",
            s.name
        );
        for f in &s.fields {
            let t = py_type(f.ctype);
            if f.len == 1 {
                let _ = writeln!(p, "        (\"{}\", {t}),", f.name);
            } else {
                let _ = writeln!(p, "        (\"{}\", {t} * {}),", f.name, f.len);
            }
        }
        let _ = write!(
            p,
            "    ]\n\n    @staticmethod\n    def type_name() -> str:\n        \"\"\"The iceoryx2 type name.\"\"\"\n        return \"{}\"\n\n\nassert ctypes.sizeof({class}) == {}, \"size of {class}\"\n",
            s.type_name, s.size
        );
        for f in &s.fields {
            let _ = writeln!(
                p,
                "assert {class}.{}.offset == {}, \"offset of {class}.{}\"",
                f.name, f.offset, f.name
            );
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn every_field_is_listed_once_and_they_fill_each_struct() {
        for s in structs() {
            // Fields in order, not overlapping, ending inside the struct (padding allowed).
            let mut end = 0;
            for f in &s.fields {
                assert!(f.offset >= end, "{}.{} overlaps", s.name, f.name);
                end = f.offset + f.len * c_size(f.ctype);
            }
            assert!(
                end <= s.size && s.size - end < 8,
                "{}: {end} of {}",
                s.name,
                s.size
            );
        }
    }

    /// Bytes of one element of a C type of the table.
    fn c_size(ctype: &str) -> usize {
        match ctype {
            "uint8_t" => 1,
            "uint32_t" | "float" => 4,
            "uint64_t" | "double" => 8,
            "struct dcmrta_task_entry" => size_of::<TaskEntry>(),
            "struct dcmrta_grid_index" => size_of::<GridIndex>(),
            other => panic!("unknown C type {other}"),
        }
    }

    #[test]
    fn the_checked_in_c_header_and_python_layouts_are_the_generated_ones() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../clients");
        for (file, want) in [
            ("c/dcmrta_ipc.h", c_header()),
            ("python/dcmrta_client/layouts.py", python_layouts()),
        ] {
            let path = root.join(file);
            if std::env::var_os("DCMRTA_BLESS").is_some() {
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(&path, &want).unwrap();
            }
            let got = std::fs::read_to_string(&path).unwrap_or_default();
            assert!(
                got == want,
                "{} is not what ipc-schema generates; regenerate it with \
                 DCMRTA_BLESS=1 cargo test -p ipc-schema checked_in",
                path.display()
            );
        }
    }

    #[test]
    fn the_c_header_compiles_with_its_layout_assertions() {
        let dir = std::env::temp_dir().join(format!("dcmrta-cheader-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("dcmrta_ipc.h"), c_header()).unwrap();
        std::fs::write(
            dir.join("use.c"),
            "#include \"dcmrta_ipc.h\"\nint dcmrta_bodies(const struct dcmrta_snapshot_header *h) { return (int)h->n_bodies; }\n",
        )
        .unwrap();
        let out = std::process::Command::new("cc")
            .args([
                "-std=c11", "-Wall", "-Wextra", "-Werror", "-c", "use.c", "-o", "use.o",
            ])
            .current_dir(&dir)
            .output()
            .expect("a C compiler `cc` (CI installs one)");
        let _ = std::fs::remove_dir_all(&dir);
        assert!(
            out.status.success(),
            "cc refused the header:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
