// x * y of one format into the same format (the left operand's, src/arith/fixed.rs
// `Mul`): the exact product at 2 FRAC fractional bits, rounded and overflowed.
// Combinational.
`timescale 1ns / 1ps
module fx_mul #(
    parameter W        = 48,
    parameter FRAC     = 24,
    parameter SIGNED   = 1,
    parameter ROUND    = 0,
    parameter OVERFLOW = 1
) (
    input  wire [W-1:0] x,
    input  wire [W-1:0] y,
    output wire [W-1:0] q
);
    wire signed [W:0]     xe = {(SIGNED != 0) & x[W-1], x};
    wire signed [W:0]     ye = {(SIGNED != 0) & y[W-1], y};
    wire signed [2*W+1:0] p  = xe * ye;
    fx_requant #(.IW(2 * W + 2), .IFRAC(2 * FRAC), .W(W), .FRAC(FRAC), .SIGNED(SIGNED),
                 .ROUND(ROUND), .OVERFLOW(OVERFLOW)) fit (.x(p), .q(q));
endmodule
