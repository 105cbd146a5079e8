// The upper bound of a quadric over the normalised box [-1, 1]^3 (eq. 10; tight: the
// sign-aware variant), src/units/envelope_tester.rs `upper_bound`:
//
//   upper = a44 + (sq + lin)
//   lin   = |a12| + |a13| + |a23| + |a14| + |a24| + |a34|      (added left to right)
//   sq    = t(a11) + t(a22) + t(a33),  t(x) = max(x, 0) when tight, |x| otherwise
//
// Every add and |x| overflows in the coefficient format (nothing rounds). The bus holds
// the ten coefficients a11 a22 a33 a12 a13 a23 a14 a24 a34 a44, a11 in the most
// significant W bits. Combinational.
`timescale 1ns / 1ps
module envelope_bound #(
    parameter W        = 48,  // coefficient format: word bits
    parameter SIGNED   = 1,   //   1: two's complement
    parameter ROUND    = 0,   //   rounding (no rounding happens here)
    parameter OVERFLOW = 1    //   0 wrap, 1 sat
) (
    input  wire [10*W-1:0] coefs,
    input  wire            tight,   // 1: sign-aware bound, 0: the paper's
    output wire [W-1:0]    upper
);
`include "fx_ops.vh"
    wire [W-1:0] a11 = coefs[9*W +: W];
    wire [W-1:0] a22 = coefs[8*W +: W];
    wire [W-1:0] a33 = coefs[7*W +: W];
    wire [W-1:0] a12 = coefs[6*W +: W];
    wire [W-1:0] a13 = coefs[5*W +: W];
    wire [W-1:0] a23 = coefs[4*W +: W];
    wire [W-1:0] a14 = coefs[3*W +: W];
    wire [W-1:0] a24 = coefs[2*W +: W];
    wire [W-1:0] a34 = coefs[1*W +: W];
    wire [W-1:0] a44 = coefs[0*W +: W];

    wire [W-1:0] lin = fx_add(fx_add(fx_add(fx_add(fx_add(fx_abs(a12), fx_abs(a13)),
                       fx_abs(a23)), fx_abs(a14)), fx_abs(a24)), fx_abs(a34));
    wire [W-1:0] t11 = tight ? fx_max0(a11) : fx_abs(a11);
    wire [W-1:0] t22 = tight ? fx_max0(a22) : fx_abs(a22);
    wire [W-1:0] t33 = tight ? fx_max0(a33) : fx_abs(a33);
    wire [W-1:0] sq  = fx_add(fx_add(t11, t22), t33);
    assign upper = fx_add(a44, fx_add(sq, lin));
endmodule
