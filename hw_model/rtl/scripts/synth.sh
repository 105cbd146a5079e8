#!/usr/bin/env bash
# Synthesize every unit with Yosys (`synth`, generic cells) at small parameters (16-bit
# words, 2 nodes, 4 depth levels, small tables) to check that the RTL is synthesizable;
# prints each unit's cell count. Exit 1 on any error.
#
#   bash hw_model/rtl/scripts/synth.sh
set -u
R="$(cd "$(dirname "$0")/.." && pwd)"
L="$R/lib/fx_requant.v $R/lib/fx_cast.v $R/lib/fx_mul.v $R/lib/fx_add.v $R/lib/pipe_shell.v"
ET="$R/units/envelope_bound.v $R/units/envelope_tester_dp.v"
F16="-set W 16 -set FRAC 12"
P16="-set PW 16 -set PFRAC 8"
D="$(mktemp -d)"
trap 'rm -rf "$D"' EXIT
# Memory images of the sizes below (contents do not matter to synthesis).
for i in $(seq 16); do echo 4000000000000000; done > "$D/recip.table.mem.hex"
for i in $(seq 12); do echo 4000000000000000; done > "$D/sqrt.table.mem.hex"
for i in $(seq 4); do echo 0c90fdaa22168c23; done > "$D/atan2.angles.mem.hex"
printf '3243f6a8885a308d\n1921fb54442d1846\n' > "$D/atan2.consts.mem.hex"
fail=0
while IFS='|' read -r top src params; do
    out="$(cd "$D" && yosys -p "read_verilog -I$R/lib $L $src; chparam $params $top; synth -top $top; stat" 2>&1)"
    if echo "$out" | grep -q "ERROR"; then
        echo "$top: $(echo "$out" | grep ERROR | head -3)"; fail=1
    else
        echo "$top: $(echo "$out" | grep -E 'Number of cells' | tail -1 | tr -s ' ')"
    fi
done <<EOT
coefficient_transformer|$R/units/coefficient_transformer_dp.v $R/units/coefficient_transformer.v|$F16
envelope_tester|$ET $R/units/envelope_tester.v|$F16 -set RW 16 -set RFRAC 8
perturbation_max|$ET $R/units/perturbation_max.v|$F16 $P16
binary_depth|$ET $R/units/perturbation_max.v $R/units/depth_step.v $R/units/renormalize.v $R/units/binary_depth.v|$F16 $P16 -set NMAX 2 -set NB 2 -set LEVELS 4 -set RENORM 1
recip_unit|$R/funits/fx_requant_var.v $R/funits/recip_unit.v|-set W 16 -set FRAC 8 -set OW 16 -set OFRAC 8 -set TABLE_BITS 4 -set TABLE_WORDS 16 -set ITERATIONS 1
sqrt_unit|$R/funits/fx_requant_var.v $R/funits/sqrt_unit.v|-set W 16 -set FRAC 8 -set OW 16 -set OFRAC 8 -set TABLE_BITS 4 -set TABLE_WORDS 12 -set ITERATIONS 1
atan2_unit|$R/funits/fx_requant_var.v $R/funits/atan2_unit.v|-set W 16 -set FRAC 8 -set OW 16 -set OFRAC 8 -set ITERATIONS 4 -set ANGLES_WORDS 4
EOT
exit $fail
