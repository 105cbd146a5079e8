//! The reference RTL (`hw_model/rtl/lib`, `units`, `funits`), compiled in: `convpipe
//! synth` runs from any directory, and a cached result is keyed by the very text that was
//! synthesized.

/// One RTL file: its path under `hw_model/rtl/` and its text.
#[derive(Clone, Copy, Debug)]
pub struct Source {
    /// `lib/fx_add.v`, `units/binary_depth.v`, …
    pub path: &'static str,
    /// The file's contents.
    pub text: &'static str,
}

macro_rules! sources {
    ($($p:literal),* $(,)?) => {
        &[$(Source { path: $p, text: include_str!(concat!("../../hw_model/rtl/", $p)) }),*]
    };
}

/// Every synthesizable RTL file (the benches are not), read together for every top.
pub const SOURCES: &[Source] = sources![
    "funits/atan2_unit.v",
    "funits/fx_requant_var.v",
    "funits/recip_unit.v",
    "funits/sqrt_unit.v",
    "lib/fx_add.v",
    "lib/fx_cast.v",
    "lib/fx_mul.v",
    "lib/fx_ops.vh",
    "lib/fx_requant.v",
    "lib/pipe_shell.v",
    "units/binary_depth.v",
    "units/coefficient_transformer.v",
    "units/coefficient_transformer_dp.v",
    "units/depth_step.v",
    "units/envelope_bound.v",
    "units/envelope_tester.v",
    "units/envelope_tester_dp.v",
    "units/perturbation_max.v",
    "units/renormalize.v",
];

/// The Verilog files (not the include files), in the order Yosys reads them.
pub fn verilog() -> impl Iterator<Item = &'static Source> {
    SOURCES.iter().filter(|s| s.path.ends_with(".v"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rtl_file_is_compiled_in() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("hw_model/rtl");
        let mut on_disk = Vec::new();
        for dir in ["lib", "units", "funits"] {
            for e in std::fs::read_dir(root.join(dir)).unwrap() {
                let name = e.unwrap().file_name().to_string_lossy().into_owned();
                on_disk.push(format!("{dir}/{name}"));
            }
        }
        on_disk.sort();
        let mut ours: Vec<String> = SOURCES.iter().map(|s| s.path.to_string()).collect();
        ours.sort();
        assert_eq!(ours, on_disk);
    }
}
