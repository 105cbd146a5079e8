// An exact integer into a fixed-point word: x * 2^-IFRAC rounded to the LSB 2^-FRAC of
// the format (ROUND: 0 trn, 1 rnd, 2 rnd_conv), then wrapped or saturated (OVERFLOW:
// 0 wrap, 1 sat) into W bits, as src/arith/fixed.rs `finish` does for every result.
// The shift IFRAC - FRAC is a constant; fx_requant_var takes it at run time.
// Combinational.
`timescale 1ns / 1ps
module fx_requant #(
    parameter IW       = 64,  // input bits (two's complement)
    parameter IFRAC    = 0,   // input fractional bits
    parameter W        = 48,  // output word bits
    parameter FRAC     = 40,  // output fractional bits
    parameter SIGNED   = 1,   // output: 1 two's complement, 0 unsigned
    parameter ROUND    = 0,
    parameter OVERFLOW = 1
) (
    input  wire signed [IW-1:0] x,
    output reg         [W-1:0]  q
);
    localparam S  = IFRAC - FRAC;          // > 0: bits rounded off; < 0: bits appended
    localparam R  = (S > 0) ? S : 0;
    localparam L  = (S < 0) ? -S : 0;
    localparam XW = ((IW + L > W) ? IW + L : W) + R + 2;
    localparam signed [XW-1:0] ONE = 1;
    localparam signed [XW-1:0] LO = (SIGNED != 0) ? -(ONE <<< (W - 1)) : {XW{1'b0}};
    localparam signed [XW-1:0] HI = (SIGNED != 0) ? (ONE <<< (W - 1)) - ONE
                                                  : (ONE <<< W) - ONE;
    wire signed [XW-1:0] xe = {{(XW - IW){x[IW-1]}}, x};
    reg  signed [XW-1:0] v, rem, half;
    reg up;
    always @* begin
        if (R > 0) begin
            v    = xe >>> R;
            rem  = xe & ((ONE <<< R) - ONE);
            half = ONE <<< (R > 0 ? R - 1 : 0);
            case (ROUND)
                1:       up = (rem >= half);
                2:       up = (rem > half) || ((rem == half) && v[0]);
                default: up = 1'b0;
            endcase
            v = v + (up ? ONE : {XW{1'b0}});
        end else begin
            rem  = {XW{1'b0}};
            half = {XW{1'b0}};
            up   = 1'b0;
            v    = xe <<< L;
        end
        if (v < LO)
            q = (OVERFLOW != 0) ? LO[W-1:0] : v[W-1:0];
        else if (v > HI)
            q = (OVERFLOW != 0) ? HI[W-1:0] : v[W-1:0];
        else
            q = v[W-1:0];
    end
endmodule
