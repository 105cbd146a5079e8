// Coefficient transformer's datapath: the quadtree step of eq. (9), shifts and adds only.
//
// The coefficients of one quadric over a tile go in; those over its child (i, j) come
// out, each over its own normalised box [-1, 1]^3. Buses hold the ten coefficients in
// the paper's order with a11 in the most significant W bits and a44 in the least:
//   a11 a22 a33 a12 a13 a23 a14 a24 a34 a44
// which is also their order in the test vectors (src/units/coefficient_transformer.rs,
// `quad_child`, is the definition; every shift rounds and every add overflows in the
// coefficient format, in the order written below).
//
// Parameters: the coefficient format. FRAC does not change the logic (every operand and
// result has the same format) and is there to document the instance.
// Combinational; coefficient_transformer.v puts it behind the handshake.
`timescale 1ns / 1ps
module coefficient_transformer_dp #(
    parameter W        = 48,  // word bits
    parameter FRAC     = 40,  // fractional bits
    parameter SIGNED   = 1,   // 1: two's complement
    parameter ROUND    = 0,   // 0 trn, 1 rnd, 2 rnd_conv
    parameter OVERFLOW = 1    // 0 wrap, 1 sat
) (
    input  wire [10*W-1:0] pa,     // parent tile's coefficients
    input  wire            i_pos,  // i = +1 (right half) when 1, -1 when 0
    input  wire            j_pos,  // j = +1 (upper half) when 1, -1 when 0
    output wire [10*W-1:0] ch      // child's coefficients
);
`include "fx_ops.vh"
    /* verilator lint_off UNUSEDPARAM */
    localparam DOC_FRAC = FRAC;
    /* verilator lint_on UNUSEDPARAM */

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

    wire [W-1:0] c11 = fx_shr(a11, 2);
    wire [W-1:0] c22 = fx_shr(a22, 2);
    wire [W-1:0] c33 = a33;
    wire [W-1:0] c12 = fx_shr(a12, 2);
    wire [W-1:0] c13 = fx_shr(a13, 1);
    wire [W-1:0] c23 = fx_shr(a23, 1);
    // A14' = A14/2 + i A11/2 + j A12/4, and so on: left to right, one rounding per shift,
    // one overflow per add.
    wire [W-1:0] c14 = fx_add(fx_add(fx_shr(a14, 1), fx_sgn(fx_shr(a11, 1), i_pos)),
                              fx_sgn(fx_shr(a12, 2), j_pos));
    wire [W-1:0] c24 = fx_add(fx_add(fx_shr(a24, 1), fx_sgn(fx_shr(a12, 2), i_pos)),
                              fx_sgn(fx_shr(a22, 1), j_pos));
    wire [W-1:0] c34 = fx_add(fx_add(a34, fx_sgn(fx_shr(a13, 1), i_pos)),
                              fx_sgn(fx_shr(a23, 1), j_pos));
    // A44* = A44 + i A14/4 + j A24/4, then A44' = A44* + i A14'/2 + j A24'/2 (new A14', A24').
    wire [W-1:0] a44s = fx_add(fx_add(a44, fx_sgn(fx_shr(a14, 2), i_pos)),
                               fx_sgn(fx_shr(a24, 2), j_pos));
    wire [W-1:0] c44 = fx_add(fx_add(a44s, fx_sgn(fx_shr(c14, 1), i_pos)),
                              fx_sgn(fx_shr(c24, 1), j_pos));

    assign ch = {c11, c22, c33, c12, c13, c23, c14, c24, c34, c44};
endmodule
