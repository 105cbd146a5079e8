// Envelope tester: the upper bound of a base quadric over the normalised box and the cull
// decision of eqs. (10)-(11), with the bound R of the shell's perturbations as an input.
//
//   upper   = a44 + (sq + lin)
//   lin     = |a12| + |a13| + |a23| + |a14| + |a24| + |a34|      (added left to right)
//   sq      = t(a11) + t(a22) + t(a33),  t(x) = max(x, 0) when tight (sign-aware test),
//                                        t(x) = |x| otherwise (the paper's eq. 10)
//   outside = upper < 0 and R < -upper                             (exact compare)
//
// Every add and |x| rounds and overflows in the coefficient format; R is in its own
// (perturbation) format, and the compare is exact across the two formats, as
// src/units/envelope_tester.rs defines it. Buses as in coefficient_transformer.v (a11 in
// the most significant W bits). Synthesizable Verilog-2005, combinational.
`timescale 1ns / 1ps
module envelope_tester #(
    parameter W        = 48,  // coefficient format: word bits
    parameter FRAC     = 40,  //   fractional bits
    parameter SIGNED   = 1,   //   1: two's complement
    parameter ROUND    = 0,   //   0 trn, 1 rnd, 2 rnd_conv (no rounding happens here)
    parameter OVERFLOW = 1,   //   0 wrap, 1 sat
    parameter RW       = 48,  // perturbation-bound format: word bits
    parameter RFRAC    = 24,  //   fractional bits
    parameter RSIGNED  = 1    //   1: two's complement
) (
    input  wire [10*W-1:0] a,        // base quadric's coefficients over the tile
    input  wire [RW-1:0]   r,        // perturbation bound R over the tile (0 without)
    input  wire            tight,    // 1: sign-aware bound, 0: the paper's
    output wire [W-1:0]    upper,    // the upper bound of the base quadric
    output wire            outside   // the tile is outside the shell: cull it
);
`include "fx_ops.vh"

    wire [W-1:0] a11 = a[9*W +: W];
    wire [W-1:0] a22 = a[8*W +: W];
    wire [W-1:0] a33 = a[7*W +: W];
    wire [W-1:0] a12 = a[6*W +: W];
    wire [W-1:0] a13 = a[5*W +: W];
    wire [W-1:0] a23 = a[4*W +: W];
    wire [W-1:0] a14 = a[3*W +: W];
    wire [W-1:0] a24 = a[2*W +: W];
    wire [W-1:0] a34 = a[1*W +: W];
    wire [W-1:0] a44 = a[0*W +: W];

    wire [W-1:0] lin = fx_add(fx_add(fx_add(fx_add(fx_add(fx_abs(a12), fx_abs(a13)),
                       fx_abs(a23)), fx_abs(a14)), fx_abs(a24)), fx_abs(a34));
    wire [W-1:0] t11 = tight ? fx_max0(a11) : fx_abs(a11);
    wire [W-1:0] t22 = tight ? fx_max0(a22) : fx_abs(a22);
    wire [W-1:0] t33 = tight ? fx_max0(a33) : fx_abs(a33);
    wire [W-1:0] sq  = fx_add(fx_add(t11, t22), t33);
    assign upper = fx_add(a44, fx_add(sq, lin));

    // R < -upper, exactly: both values brought to the finer of the two LSBs.
    wire [W-1:0] nu = fx_neg(upper);
    localparam SH_U = (RFRAC > FRAC) ? RFRAC - FRAC : 0;   // shift applied to -upper
    localparam SH_R = (FRAC > RFRAC) ? FRAC - RFRAC : 0;   // shift applied to R
    localparam CW   = ((W > RW) ? W : RW) + SH_U + SH_R + 2;
    wire signed [CW-1:0] nu_x = (SIGNED != 0) ? {{(CW - W){nu[W-1]}}, nu}
                                              : {{(CW - W){1'b0}}, nu};
    wire signed [CW-1:0] r_x  = (RSIGNED != 0) ? {{(CW - RW){r[RW-1]}}, r}
                                               : {{(CW - RW){1'b0}}, r};
    wire signed [CW-1:0] nu_s = nu_x <<< SH_U;
    wire signed [CW-1:0] r_s  = r_x <<< SH_R;
    wire upper_neg = (fx_ext(upper) < FX_ZERO);
    assign outside = upper_neg && (r_s < nu_s);
endmodule
