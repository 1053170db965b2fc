//! `sgp wire`: the wire protocol as data, from the one Rust description
//! (`sgp_ipc::wire`): JSON for any language, or the Python module the
//! Python client ships (`client/python/sgp/_wire.py` is this output, and a
//! test holds the committed file to it).

use std::fmt::Write as _;

use clap::{Args, ValueEnum};
use sgp_core::cueing::CueFlags;
use sgp_core::limits::LimitKind;
use sgp_core::Status;
use sgp_ipc::wire::{self, cue_slot, Field, Kind, Scalar, CUE_FLAG_BITS, STRUCTS};
use sgp_ipc::{attributes, service};

use crate::exit::{Failure, OK};

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WireFormat {
    /// A JSON description of types, fields, statuses and settings.
    Json,
    /// The Python ctypes module of the Python client.
    Python,
}

/// Arguments of `sgp wire`.
#[derive(Debug, Clone, Args)]
pub struct WireArgs {
    /// Output format.
    #[arg(long, value_enum, default_value_t = WireFormat::Json)]
    pub format: WireFormat,
}

/// One flag of a bit set as JSON: `bit` its position (as in docs/wire.md's
/// tables), `value` its mask (`1 << bit`, what a client tests with `&`).
fn bit_entry(value: u32, name: &str) -> String {
    format!("{{\"bit\": {}, \"value\": {value}, \"name\": \"{name}\"}}", value.trailing_zeros())
}

/// The JSON description.
pub fn json() -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{{");
    let _ = writeln!(s, "  \"wire_version\": {},", wire::WIRE_VERSION);
    let _ = writeln!(s, "  \"iceoryx2_version\": \"0.10.0\",");
    let _ = writeln!(s, "  \"default_service\": \"{}\",", service::DEFAULT_SERVICE);
    let _ = writeln!(s, "  \"request_ready_suffix\": \"{}\",", service::REQUEST_READY_SUFFIX);
    let _ = writeln!(s, "  \"response_ready_suffix\": \"{}\",", service::RESPONSE_READY_SUFFIX);
    let _ = writeln!(
        s,
        "  \"settings\": {{\"enable_fire_and_forget_requests\": false, \"enable_safe_overflow_for_requests\": true, \"enable_safe_overflow_for_responses\": true, \"max_active_requests_per_client\": {}, \"max_loaned_requests\": {}, \"max_response_buffer_size\": {}}},",
        service::MAX_IN_FLIGHT,
        service::MAX_LOANED_REQUESTS,
        service::RESPONSE_BUFFER
    );
    let _ = writeln!(
        s,
        "  \"attributes\": {{\"wire_version\": \"{}\", \"serves\": \"{}\", \"platform_scheme\": \"{}\", \"platform_hash\": \"{}\", \"platform_name\": \"{}\", \"serves_physics\": \"{}\", \"serves_echo\": \"{}\"}},",
        attributes::KEY_WIRE_VERSION,
        attributes::KEY_SERVES,
        attributes::KEY_PLATFORM_SCHEME,
        attributes::KEY_PLATFORM_HASH,
        attributes::KEY_PLATFORM_NAME,
        attributes::SERVES_PHYSICS,
        attributes::SERVES_ECHO
    );
    let _ = writeln!(s, "  \"window\": {},", wire::WINDOW);
    let _ = writeln!(
        s,
        "  \"flags\": {{\"SKIP_LAMBDA\": {}, \"FK_GUESS\": {}, \"FK_COLD\": {}, \"CUE_RESET\": {}}},",
        wire::flags::SKIP_LAMBDA,
        wire::flags::FK_GUESS,
        wire::flags::FK_COLD,
        wire::flags::CUE_RESET
    );
    let _ = writeln!(
        s,
        "  \"cue_lambda_slots\": {{\"tau\": {}, \"d\": {}, \"f_d\": {}, \"omega_d\": {}}},",
        cue_slot::TAU,
        cue_slot::D,
        cue_slot::F_D,
        cue_slot::OMEGA_D
    );
    let cue_flags: Vec<String> = CUE_FLAG_BITS.iter().map(|&v| bit_entry(v, &CueFlags(v).name())).collect();
    let _ = writeln!(s, "  \"cue_flags\": [{}],", cue_flags.join(", "));
    let kinds: Vec<String> =
        Kind::ALL.iter().map(|k| format!("{{\"code\": {}, \"name\": \"{}\"}}", k.code(), k.name())).collect();
    let _ = writeln!(s, "  \"kinds\": [{}],", kinds.join(", "));
    let statuses: Vec<String> =
        Status::ALL.iter().map(|st| format!("{{\"code\": {}, \"name\": \"{}\"}}", st.code(), st.name())).collect();
    let _ = writeln!(s, "  \"statuses\": [{}],", statuses.join(", "));
    let warnings: Vec<String> = LimitKind::ALL.iter().map(|k| bit_entry(k.bit(), k.name())).collect();
    let _ = writeln!(s, "  \"warnings\": [{}],", warnings.join(", "));
    let _ = writeln!(s, "  \"structs\": [");
    for (k, (name, type_name, fields, size)) in STRUCTS.iter().enumerate() {
        let fs: Vec<String> = fields
            .iter()
            .map(|f| {
                format!(
                    "{{\"name\": \"{}\", \"offset\": {}, \"type\": \"{}\", \"count\": {}}}",
                    f.name,
                    f.offset,
                    f.scalar.name(),
                    f.count
                )
            })
            .collect();
        let comma = if k + 1 < STRUCTS.len() { "," } else { "" };
        let _ = writeln!(
            s,
            "    {{\"name\": \"{name}\", \"type_name\": \"{type_name}\", \"size\": {size}, \"align\": 8, \"fields\": [{}]}}{comma}",
            fs.join(", ")
        );
    }
    let _ = writeln!(s, "  ]");
    let _ = writeln!(s, "}}");
    s
}

/// The Python `struct` format of a layout: little-endian, no padding (the
/// fields tile the struct, a Rust test holds them to it).
fn struct_format(fields: &[Field]) -> String {
    let mut s = String::from("<");
    for f in fields {
        let code = match f.scalar {
            Scalar::U32 => 'I',
            Scalar::U64 => 'Q',
            Scalar::F64 => 'd',
        };
        if f.count > 1 {
            let _ = write!(s, "{}", f.count);
        }
        s.push(code);
    }
    s
}

fn ctype(f: &Field) -> String {
    let base = match f.scalar {
        Scalar::U32 => "ctypes.c_uint32",
        Scalar::U64 => "ctypes.c_uint64",
        Scalar::F64 => "ctypes.c_double",
    };
    if f.count == 1 {
        base.to_string()
    } else {
        format!("{base} * {}", f.count)
    }
}

/// Python assignments `NAME = value`, one a line.
fn py_assign(s: &mut String, items: &[(&str, &dyn std::fmt::Display)]) {
    for (name, value) in items {
        let _ = writeln!(s, "{name} = {value}");
    }
}

/// A Python string literal of text that needs no escapes (service names,
/// attribute keys).
struct Quoted<'a>(&'a str);

impl std::fmt::Display for Quoted<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "\"{}\"", self.0)
    }
}

/// A Python dict `name` of `code: "label"` items after the comment line
/// `comment`, and a blank line.
fn py_names<L: std::fmt::Display>(s: &mut String, comment: &str, name: &str, items: impl Iterator<Item = (u32, L)>) {
    let _ = writeln!(s, "# {comment}");
    let _ = writeln!(s, "{name} = {{");
    for (code, label) in items {
        let _ = writeln!(s, "    {code}: \"{label}\",");
    }
    let _ = writeln!(s, "}}");
    let _ = writeln!(s);
}

/// A Python `enum.IntEnum` class `class` (two blank lines before it) with
/// the docstring `doc` and a member NAME = code per item.
fn py_int_enum<'a>(s: &mut String, class: &str, doc: &str, items: impl Iterator<Item = (&'a str, u32)>) {
    let _ = writeln!(s);
    let _ = writeln!(s, "class {class}(enum.IntEnum):");
    let _ = writeln!(s, "    \"\"\"{doc}\"\"\"");
    let _ = writeln!(s);
    for (name, code) in items {
        let _ = writeln!(s, "    {} = {code}", name.to_ascii_uppercase());
    }
}

/// The Python module.
pub fn python() -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# GENERATED by `sgp wire --format python` from shared/ipc/src/wire/: do not edit.");
    let _ = writeln!(s, "# A test (client/cli/tests/wire_python.rs) fails when this file is stale.");
    let _ =
        writeln!(s, "\"\"\"The sgp wire protocol v{} as ctypes structures and constants.\"\"\"", wire::WIRE_VERSION);
    let _ = writeln!(s);
    let _ = writeln!(s, "import ctypes");
    let _ = writeln!(s, "import enum");
    let _ = writeln!(s);
    py_assign(
        &mut s,
        &[
            ("WIRE_VERSION", &wire::WIRE_VERSION),
            ("ICEORYX2_VERSION", &Quoted("0.10.0")),
            ("DEFAULT_SERVICE", &Quoted(service::DEFAULT_SERVICE)),
            ("REQUEST_READY_SUFFIX", &Quoted(service::REQUEST_READY_SUFFIX)),
            ("RESPONSE_READY_SUFFIX", &Quoted(service::RESPONSE_READY_SUFFIX)),
            ("MAX_IN_FLIGHT", &service::MAX_IN_FLIGHT),
            ("WINDOW", &wire::WINDOW),
            ("FLAG_SKIP_LAMBDA", &wire::flags::SKIP_LAMBDA),
            ("FLAG_FK_GUESS", &wire::flags::FK_GUESS),
            ("FLAG_FK_COLD", &wire::flags::FK_COLD),
            ("FLAG_CUE_RESET", &wire::flags::CUE_RESET),
        ],
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "# Kind cue: where SampleOut.lambda keeps tau (6), d (6), f_d (3), omega_d (3).");
    py_assign(
        &mut s,
        &[
            ("CUE_TAU", &cue_slot::TAU),
            ("CUE_D", &cue_slot::D),
            ("CUE_F_D", &cue_slot::F_D),
            ("CUE_OMEGA_D", &cue_slot::OMEGA_D),
        ],
    );
    py_names(
        &mut s,
        "Kind cue: SampleOut.iterations bits (what the cueing did): value (1 << bit) -> name.",
        "CUE_FLAG_NAMES",
        CUE_FLAG_BITS.iter().map(|&b| (b, CueFlags(b).name())),
    );
    s.push_str(
        "# Builder settings a client passes when it opens the service (never the limits).
ENABLE_FIRE_AND_FORGET_REQUESTS = False
ENABLE_SAFE_OVERFLOW_FOR_REQUESTS = True
ENABLE_SAFE_OVERFLOW_FOR_RESPONSES = True

",
    );
    let _ = writeln!(s, "# The request-response service's attributes: what the daemon serves (docs/wire.md).");
    py_assign(
        &mut s,
        &[
            ("ATTR_WIRE_VERSION", &Quoted(attributes::KEY_WIRE_VERSION)),
            ("ATTR_SERVES", &Quoted(attributes::KEY_SERVES)),
            ("ATTR_PLATFORM_SCHEME", &Quoted(attributes::KEY_PLATFORM_SCHEME)),
            ("ATTR_PLATFORM_HASH", &Quoted(attributes::KEY_PLATFORM_HASH)),
            ("ATTR_PLATFORM_NAME", &Quoted(attributes::KEY_PLATFORM_NAME)),
            ("SERVES_PHYSICS", &Quoted(attributes::SERVES_PHYSICS)),
            ("SERVES_ECHO", &Quoted(attributes::SERVES_ECHO)),
        ],
    );
    let _ = writeln!(s);
    py_names(
        &mut s,
        "SampleOut.warnings bits (design limits broken by an ok inverse answer): value (1 << bit) -> name.",
        "WARNING_NAMES",
        LimitKind::ALL.iter().map(|k| (k.bit(), k.name())),
    );
    py_names(
        &mut s,
        "Status codes: code -> name.",
        "STATUS_NAMES",
        Status::ALL.iter().map(|st| (st.code(), st.name())),
    );
    py_int_enum(
        &mut s,
        "Status",
        "Status codes (docs/wire.md); `label` and `str()` give the name (`ok`, ...).",
        Status::ALL.iter().map(|st| (st.name(), st.code())),
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "    @property");
    let _ = writeln!(s, "    def label(self) -> str:");
    let _ = writeln!(s, "        \"\"\"The status name of docs/wire.md and of the CSV output (`ok`, ...).\"\"\"");
    let _ = writeln!(s, "        return STATUS_NAMES[self.value]");
    let _ = writeln!(s);
    let _ = writeln!(s, "    def __str__(self) -> str:");
    let _ = writeln!(
        s,
        "        \"\"\"Prints as its name (`ok`, ...), as the Rust side does; compares equal to its code.\"\"\""
    );
    let _ = writeln!(s, "        return STATUS_NAMES[self.value]");
    let _ = writeln!(s);
    let _ = writeln!(s, "    def __format__(self, spec: str) -> str:");
    let _ = writeln!(s, "        \"\"\"f-strings show the name too; integer specs (`d`, `x`, ...) the code.\"\"\"");
    let _ = writeln!(s, "        if spec and spec[-1] in \"bcdnoxX\":");
    let _ = writeln!(s, "            return format(int(self), spec)");
    let _ = writeln!(s, "        return format(str(self), spec)");
    let _ = writeln!(s);
    let kinds = Kind::ALL.iter().map(|k| (k.name(), k.code()));
    py_int_enum(&mut s, "Kind", "Request kinds (docs/wire.md): the header's `kind`.", kinds);
    for (name, type_name, fields, size) in STRUCTS {
        let _ = writeln!(s);
        let _ = writeln!(s);
        let _ = writeln!(s, "class {name}(ctypes.Structure):");
        let _ = writeln!(s, "    \"\"\"`{type_name}`: {size} bytes, alignment 8 (see docs/wire.md).\"\"\"");
        let _ = writeln!(s);
        let _ = writeln!(s, "    _fields_ = [");
        for f in fields {
            let _ = writeln!(s, "        (\"{}\", {}),", f.name, ctype(f));
        }
        let _ = writeln!(s, "    ]");
        let _ = writeln!(s);
        let _ = writeln!(s, "    # (name, offset, size) of every field, for the layout test.");
        let layout: Vec<String> =
            fields.iter().map(|f| format!("(\"{}\", {}, {})", f.name, f.offset, f.size())).collect();
        let _ = writeln!(s, "    LAYOUT = [{}]", layout.join(", "));
        let _ = writeln!(s, "    SIZE = {size}");
        let _ = writeln!(s, "    # The same layout as a `struct` module format (little-endian, no padding).");
        let _ = writeln!(s, "    FORMAT = \"{}\"", struct_format(fields));
        let _ = writeln!(s);
        let _ = writeln!(s, "    @staticmethod");
        let _ = writeln!(s, "    def type_name() -> str:");
        let _ = writeln!(s, "        return \"{type_name}\"");
    }
    s
}

/// `sgp wire`.
pub fn run(a: &WireArgs) -> Result<u8, Failure> {
    match a.format {
        WireFormat::Json => print!("{}", json()),
        WireFormat::Python => print!("{}", python()),
    }
    Ok(OK)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn struct_formats_follow_the_fields() {
        use sgp_ipc::wire::{REQUEST_FIELDS, REQUEST_HEADER_FIELDS, RESPONSE_FIELDS, RESPONSE_HEADER_FIELDS};
        assert_eq!(struct_format(&REQUEST_FIELDS), "<d6d6d6d");
        assert_eq!(struct_format(&REQUEST_HEADER_FIELDS), "<2QQQII6d");
        assert_eq!(struct_format(&RESPONSE_HEADER_FIELDS), "<QQIIIIQQ");
        assert_eq!(struct_format(&RESPONSE_FIELDS), "<IId6d6d6d18ddddII");
    }

    /// `bit` is a flag's position, as in docs/wire.md's tables ("| 4 | 16 |
    /// `limb_collision` |"), `value` its mask.
    #[test]
    fn json_flags_give_the_bit_position_and_the_value() {
        let doc: serde_json::Value = serde_json::from_str(&json()).expect("valid JSON");
        let warnings = doc["warnings"].as_array().unwrap();
        assert_eq!(warnings.len(), LimitKind::ALL.len());
        for (w, k) in warnings.iter().zip(LimitKind::ALL) {
            let (bit, value) = (w["bit"].as_u64().unwrap(), w["value"].as_u64().unwrap());
            assert_eq!((value, w["name"].as_str().unwrap()), (u64::from(k.bit()), k.name()));
            assert_eq!(1 << bit, value, "{}", k.name());
        }
        assert_eq!(warnings[4]["bit"], 4);
        assert_eq!(warnings[4]["value"], 16);
        let cue = doc["cue_flags"].as_array().unwrap();
        assert_eq!(cue[1]["name"], "governed");
        assert_eq!((cue[1]["bit"].as_u64(), cue[1]["value"].as_u64()), (Some(1), Some(2)));
    }

    #[test]
    fn the_python_module_has_every_status_and_struct() {
        let py = python();
        for st in Status::ALL {
            assert!(py.contains(&format!("    {} = {}\n", st.name().to_ascii_uppercase(), st.code())), "{st}");
        }
        for k in Kind::ALL {
            assert!(py.contains(&format!("    {} = {}\n", k.name().to_ascii_uppercase(), k.code())), "{k:?}");
        }
        assert!(
            py.contains("FLAG_CUE_RESET = 8\n")
                && py.contains("CUE_F_D = 12\n")
                && py.contains("    2: \"governed\",\n")
        );
        for (name, type_name, _, size) in STRUCTS {
            assert!(py.contains(&format!("class {name}(ctypes.Structure):")));
            assert!(py.contains(&format!("        return \"{type_name}\"")));
            assert!(py.contains(&format!("    SIZE = {size}\n")));
        }
    }
}
