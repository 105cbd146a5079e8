// The binary depth step (src/units/coefficient_transformer.rs `depth_child`): the
// coefficients of one quadric over depth child k = +-1 of its box (k = -1 the near half),
// each shift rounding and each add overflowing in the coefficient format, in this order:
//
//   c33 = a33/4   c13 = a13/2   c23 = a23/2
//   c34 = a34/2 + k a33/2       c14 = a14 + k a13/2      c24 = a24 + k a23/2
//   c44 = (a44 + k a34/2) + a33/4                        (a11, a22, a12 unchanged)
//
// Bus order as envelope_bound.v (a11 in the most significant W bits). Combinational.
`timescale 1ns / 1ps
module depth_step #(
    parameter W        = 48,
    parameter SIGNED   = 1,
    parameter ROUND    = 0,
    parameter OVERFLOW = 1
) (
    input  wire [10*W-1:0] pa,      // the box's coefficients
    input  wire            k_pos,   // k = +1 (far half) when 1, -1 when 0
    output wire [10*W-1:0] ch       // the child's
);
`include "fx_ops.vh"
    wire [W-1:0] a11 = pa[9*W +: W];
    wire [W-1:0] a22 = pa[8*W +: W];
    wire [W-1:0] a33 = pa[7*W +: W];
    wire [W-1:0] a12 = pa[6*W +: W];
    wire [W-1:0] a13 = pa[5*W +: W];
    wire [W-1:0] a23 = pa[4*W +: W];
    wire [W-1:0] a14 = pa[3*W +: W];
    wire [W-1:0] a24 = pa[2*W +: W];
    wire [W-1:0] a34 = pa[1*W +: W];
    wire [W-1:0] a44 = pa[0*W +: W];

    wire [W-1:0] c33 = fx_shr(a33, 2);
    wire [W-1:0] c13 = fx_shr(a13, 1);
    wire [W-1:0] c23 = fx_shr(a23, 1);
    wire [W-1:0] c34 = fx_add(fx_shr(a34, 1), fx_sgn(fx_shr(a33, 1), k_pos));
    wire [W-1:0] c14 = fx_add(a14, fx_sgn(c13, k_pos));
    wire [W-1:0] c24 = fx_add(a24, fx_sgn(c23, k_pos));
    wire [W-1:0] c44 = fx_add(fx_add(a44, fx_sgn(fx_shr(a34, 1), k_pos)), c33);

    assign ch = {a11, a22, c33, a12, c13, c23, c14, c24, c34, c44};
endmodule
