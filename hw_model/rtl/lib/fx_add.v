// x + y of one format (no rounding: the LSBs agree), wrapped or saturated. For a module
// whose second format cannot use fx_ops.vh (which is bound to the module's W).
// Combinational.
`timescale 1ns / 1ps
module fx_add #(
    parameter W        = 48,
    parameter SIGNED   = 1,
    parameter OVERFLOW = 1
) (
    input  wire [W-1:0] x,
    input  wire [W-1:0] y,
    output wire [W-1:0] q
);
    wire signed [W+1:0] xe = {{2{(SIGNED != 0) & x[W-1]}}, x};
    wire signed [W+1:0] ye = {{2{(SIGNED != 0) & y[W-1]}}, y};
    wire signed [W+1:0] s  = xe + ye;
    fx_requant #(.IW(W + 2), .IFRAC(0), .W(W), .FRAC(0), .SIGNED(SIGNED),
                 .ROUND(0), .OVERFLOW(OVERFLOW)) fit (.x(s), .q(q));
endmodule
