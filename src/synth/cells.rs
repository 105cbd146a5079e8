//! Area of Yosys's generic cells in NAND2-equivalent gates (GE), and which cells are
//! flip-flops.
//!
//! `synth` maps a design to Yosys's internal gate library (`$_AND_`, `$_XOR_`, `$_MUX_`,
//! flip-flops with enables and resets …). Each cell's weight is the area of the standard
//! cell it stands for, divided by a two-input NAND's: the X1 cells of an open 45 nm
//! library (NAND2 0.798 µm², inverter 0.532, AND2/OR2 1.064, XOR2/XNOR2 1.596, MUX2 1.862,
//! AOI21 1.064, AOI22 1.330, DFF 4.522, DFF with reset 5.320, with set and reset 6.384,
//! latch 2.394). A flip-flop with an enable is a flip-flop and a MUX2; a synchronous reset
//! adds an AND2 (docs/exploration.md, "Synthesis").

/// The gate equivalents of one cell of type `ty` (`$_XOR_`, `$_SDFFE_PP0N_`, …), or
/// `None` for a type outside the generic gate library.
pub fn gate_equivalents(ty: &str) -> Option<f64> {
    const DFF: f64 = 4.522 / 0.798;
    const DFFR: f64 = 5.320 / 0.798;
    const DFFSR: f64 = 6.384 / 0.798;
    const MUX: f64 = 1.862 / 0.798;
    const AND: f64 = 1.064 / 0.798;
    let ge = match ty {
        "$_BUF_" => 1.0,
        "$_NOT_" => 0.532 / 0.798,
        "$_NAND_" | "$_NOR_" => 1.0,
        "$_AND_" | "$_OR_" | "$_ANDNOT_" | "$_ORNOT_" => AND,
        "$_XOR_" | "$_XNOR_" => 1.596 / 0.798,
        "$_MUX_" | "$_NMUX_" => MUX,
        "$_AOI3_" | "$_OAI3_" => 1.064 / 0.798,
        "$_AOI4_" | "$_OAI4_" => 1.330 / 0.798,
        _ => return flip_flop(ty, DFF, DFFR, DFFSR, MUX, AND),
    };
    Some(ge)
}

/// Flip-flops and latches by their name's prefix: `$_DFF_P_`, `$_DFF_PN0_` (asynchronous
/// reset), `$_DFFE_…` (enable), `$_SDFF_…` (synchronous reset), `$_SDFFE_…`,
/// `$_SDFFCE_…`, `$_DFFSR_…`, `$_DFFSRE_…`, `$_ALDFF_…`, `$_DLATCH_…`.
fn flip_flop(ty: &str, dff: f64, dffr: f64, dffsr: f64, mux: f64, and: f64) -> Option<f64> {
    let body = ty.strip_prefix("$_")?.strip_suffix('_')?;
    let (kind, pol) = body.split_once('_')?;
    // Polarity letters P/N and reset values 0/1 only.
    if pol.is_empty() || !pol.chars().all(|c| matches!(c, 'P' | 'N' | '0' | '1')) {
        return None;
    }
    Some(match kind {
        // `$_DFF_P_` has one letter; with an asynchronous reset three (`PN0`).
        "DFF" if pol.len() == 1 => dff,
        "DFF" => dffr,
        "DFFE" if pol.len() == 2 => dff + mux,
        "DFFE" => dffr + mux,
        "SDFF" => dff + and,
        "SDFFE" | "SDFFCE" => dff + mux + and,
        "DFFSR" | "ALDFF" => dffsr,
        "DFFSRE" | "ALDFFE" => dffsr + mux,
        "DLATCH" if pol.len() == 1 => 2.394 / 0.798,
        "DLATCH" | "DLATCHSR" => 2.394 / 0.798 + and,
        "SR" => 2.0,
        _ => return None,
    })
}

/// Whether cells of type `ty` hold state (one bit each).
pub fn is_register(ty: &str) -> bool {
    ["$_DFF", "$_SDFF", "$_ALDFF", "$_DLATCH", "$_SR_"]
        .iter()
        .any(|p| ty.starts_with(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_generic_cell_has_a_weight_and_nand2_is_one() {
        assert_eq!(gate_equivalents("$_NAND_"), Some(1.0));
        for ty in [
            "$_NOT_",
            "$_AND_",
            "$_ORNOT_",
            "$_XNOR_",
            "$_MUX_",
            "$_DFF_P_",
            "$_DFF_PN0_",
            "$_DFFE_PP_",
            "$_DFFE_PN0P_",
            "$_SDFF_PP0_",
            "$_SDFFE_PP0N_",
            "$_SDFFCE_PN1N_",
            "$_DLATCH_P_",
        ] {
            let g = gate_equivalents(ty).unwrap_or_else(|| panic!("{ty}"));
            assert!(g > 0.5 && g < 12.0, "{ty} {g}");
        }
        assert!(gate_equivalents("$_SDFFE_PP0N_") > gate_equivalents("$_DFF_P_"));
        assert_eq!(gate_equivalents("$add"), None);
        assert_eq!(gate_equivalents("$_FOO_P_"), None);
        assert!(is_register("$_SDFFCE_PN0N_") && !is_register("$_XOR_"));
    }
}
