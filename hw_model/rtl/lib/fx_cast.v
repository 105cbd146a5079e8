// A word of one format converted into another (src/arith/fixed.rs `cast`/`to`): the
// exact value, rounded by the destination's ROUND and brought into its word by its
// OVERFLOW. Combinational.
`timescale 1ns / 1ps
module fx_cast #(
    parameter SW       = 48,  // source word bits
    parameter SFRAC    = 40,  // source fractional bits
    parameter SSIGNED  = 1,   // source: 1 two's complement
    parameter W        = 48,  // destination word bits
    parameter FRAC     = 24,  // destination fractional bits
    parameter SIGNED   = 1,
    parameter ROUND    = 0,
    parameter OVERFLOW = 1
) (
    input  wire [SW-1:0] x,
    output wire [W-1:0]  q
);
    wire signed [SW:0] xe = {(SSIGNED != 0) & x[SW-1], x};
    fx_requant #(.IW(SW + 1), .IFRAC(SFRAC), .W(W), .FRAC(FRAC), .SIGNED(SIGNED),
                 .ROUND(ROUND), .OVERFLOW(OVERFLOW)) fit (.x(xe), .q(q));
endmodule
