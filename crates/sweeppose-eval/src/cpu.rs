//! The CPU a speed figure was measured on: its model name, family and model
//! numbers and the instruction-set flags the kernels choose by, from
//! `/proc/cpuinfo`. Machines of one kind differ (a Xeon with AMX, a Zen 4
//! with AVX-512, a Zen 3 with AVX2 only), so every benchmark names its CPU
//! and no ratio mixes two.

use serde::Serialize;

/// The flags that decide which kernel runs or could be written, in this
/// order: what a reader of a speed figure needs, not the CPU's whole list.
pub const KERNEL_FLAGS: [&str; 12] = [
    "sse4_2",
    "avx",
    "fma",
    "avx2",
    "avx512f",
    "avx512bw",
    "avx512vl",
    "avx512_vnni",
    "avx512_bf16",
    "avx_vnni",
    "amx_bf16",
    "amx_int8",
];

/// The CPU of this machine, as the benchmark reports it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Cpu {
    /// `model name` of the first processor (`"unknown"` where there is none).
    pub model: String,
    /// `cpu family` and `model`, which tell CPU generations apart where the
    /// name does not (a virtual machine's "AMD EPYC").
    pub family: Option<u32>,
    pub model_number: Option<u32>,
    /// Of [`KERNEL_FLAGS`], those the CPU has, in that order.
    pub flags: Vec<&'static str>,
}

impl Cpu {
    /// The first processor of a `/proc/cpuinfo` text. Lines are `key : value`;
    /// a missing key leaves its field unknown rather than failing: the
    /// benchmark must run where the file differs (other kernels, containers).
    pub fn parse(cpuinfo: &str) -> Cpu {
        let first = cpuinfo.split("\n\n").next().unwrap_or("");
        let field = |key: &str| {
            first.lines().find_map(|l| {
                let (k, v) = l.split_once(':')?;
                (k.trim() == key).then(|| v.trim().to_string())
            })
        };
        let present: Vec<String> =
            field("flags").unwrap_or_default().split_whitespace().map(str::to_string).collect();
        Cpu {
            model: field("model name").unwrap_or_else(|| "unknown".into()),
            family: field("cpu family").and_then(|v| v.parse().ok()),
            model_number: field("model").and_then(|v| v.parse().ok()),
            flags: KERNEL_FLAGS.into_iter().filter(|f| present.iter().any(|p| p == f)).collect(),
        }
    }

    /// This machine's CPU; unknown fields where `/proc/cpuinfo` cannot be
    /// read (not Linux).
    pub fn this_machine() -> Cpu {
        Cpu::parse(&std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default())
    }

    /// One line for a table's caption: `AMD EPYC (family 25, model 1; fma avx2)`.
    pub fn describe(&self) -> String {
        let num = |n: Option<u32>| n.map_or_else(|| "?".to_string(), |n| n.to_string());
        format!(
            "{} (family {}, model {}; {})",
            self.model,
            num(self.family),
            num(self.model_number),
            if self.flags.is_empty() {
                "no listed flags".to_string()
            } else {
                self.flags.join(" ")
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ZEN3: &str = "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\nmodel\t\t: 1\n\
        model name\t: AMD EPYC\nflags\t\t: fpu sse4_2 avx fma avx2 bmi2\n\n\
        processor\t: 1\nmodel name\t: something else\n";

    #[test]
    fn the_first_processor_is_read_with_the_kernel_flags_only() {
        let cpu = Cpu::parse(ZEN3);
        assert_eq!(cpu.model, "AMD EPYC");
        assert_eq!((cpu.family, cpu.model_number), (Some(25), Some(1)));
        assert_eq!(cpu.flags, ["sse4_2", "avx", "fma", "avx2"]);
        assert_eq!(cpu.describe(), "AMD EPYC (family 25, model 1; sse4_2 avx fma avx2)");
        let json = serde_json::to_string(&cpu).unwrap();
        assert_eq!(
            json,
            r#"{"model":"AMD EPYC","family":25,"model_number":1,"flags":["sse4_2","avx","fma","avx2"]}"#
        );
    }

    #[test]
    fn a_flag_is_matched_whole_and_missing_fields_stay_unknown() {
        // "avx512f" must not make "avx512fp16"-only lists claim it, nor
        // "avx" be read from "avx2".
        let cpu = Cpu::parse("flags : avx2 avx512fp16 amx_tile\n");
        assert_eq!(cpu.flags, ["avx2"]);
        assert_eq!((cpu.model.as_str(), cpu.family, cpu.model_number), ("unknown", None, None));
        assert_eq!(Cpu::parse("").flags, Vec::<&str>::new());
    }

    #[test]
    fn this_machine_has_a_model_on_linux() {
        let cpu = Cpu::this_machine();
        if std::path::Path::new("/proc/cpuinfo").exists() {
            assert_ne!(cpu.model, "unknown", "{cpu:?}");
        } else {
            eprintln!("skipped: no /proc/cpuinfo on this system");
        }
    }
}
