// Envelope tester's datapath: the upper bound of a base quadric over the normalised box
// (envelope_bound.v) and the cull decision of eq. (11), with the bound R of the shell's
// perturbations as an input in its own (perturbation) format:
//
//   outside = upper < 0 and R < -upper       (exact compare across the two formats)
//
// as src/units/envelope_tester.rs `outside` defines it. Combinational; envelope_tester.v
// puts it behind the handshake, binary_depth.v tests its depth cells with it.
`timescale 1ns / 1ps
module envelope_tester_dp #(
    parameter W        = 48,  // coefficient format: word bits
    parameter FRAC     = 40,  //   fractional bits
    parameter SIGNED   = 1,   //   1: two's complement
    parameter ROUND    = 0,   //   0 trn, 1 rnd, 2 rnd_conv (no rounding happens here)
    parameter OVERFLOW = 1,   //   0 wrap, 1 sat
    parameter RW       = 48,  // perturbation-bound format: word bits
    parameter RFRAC    = 24,  //   fractional bits
    parameter RSIGNED  = 1    //   1: two's complement
) (
    input  wire [10*W-1:0] coefs,    // base quadric's coefficients over the box
    input  wire [RW-1:0]   r_in,     // perturbation bound R over the box (0 without)
    input  wire            tight,    // 1: sign-aware bound, 0: the paper's
    output wire [W-1:0]    upper,    // the upper bound of the base quadric
    output wire            outside   // the box is outside the shell: cull it
);
`include "fx_ops.vh"
    envelope_bound #(.W(W), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW))
        bound (.coefs(coefs), .tight(tight), .upper(upper));

    // R < -upper, exactly: both values brought to the finer of the two LSBs.
    wire [W-1:0] nu = fx_neg(upper);
    localparam SH_U = (RFRAC > FRAC) ? RFRAC - FRAC : 0;   // shift applied to -upper
    localparam SH_R = (FRAC > RFRAC) ? FRAC - RFRAC : 0;   // shift applied to R
    localparam CW   = ((W > RW) ? W : RW) + SH_U + SH_R + 2;
    wire signed [CW-1:0] nu_x = (SIGNED != 0) ? {{(CW - W){nu[W-1]}}, nu}
                                              : {{(CW - W){1'b0}}, nu};
    wire signed [CW-1:0] r_x  = (RSIGNED != 0) ? {{(CW - RW){r_in[RW-1]}}, r_in}
                                               : {{(CW - RW){1'b0}}, r_in};
    wire signed [CW-1:0] nu_s = nu_x <<< SH_U;
    wire signed [CW-1:0] r_s  = r_x <<< SH_R;
    assign outside = fx_isneg(upper) && (r_s < nu_s);
endmodule
