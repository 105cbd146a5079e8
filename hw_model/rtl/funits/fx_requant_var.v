// An exact integer into a fixed-point word, with its fractional bits given at run time:
// x * 2^-xfrac rounded to the LSB 2^-FRAC of the output format (ROUND), then wrapped or
// saturated (OVERFLOW) into W bits: src/arith/fixed.rs `finish`, for a function unit
// whose result's scale follows its operand's leading-zero count. Shifts beyond the
// word change no result and are clamped. Combinational.
`timescale 1ns / 1ps
module fx_requant_var #(
    parameter IW       = 66,  // input bits (two's complement)
    parameter SB       = 12,  // bits of xfrac (two's complement)
    parameter W        = 48,  // output word bits
    parameter FRAC     = 40,  // output fractional bits
    parameter SIGNED   = 1,
    parameter ROUND    = 0,
    parameter OVERFLOW = 1
) (
    input  wire signed [IW-1:0] x,
    input  wire signed [SB-1:0] xfrac,
    output reg         [W-1:0]  q
);
    localparam XW = IW + W + 4;
    localparam signed [XW-1:0] ONE = 1;
    localparam signed [XW-1:0] LO = (SIGNED != 0) ? -(ONE <<< (W - 1)) : {XW{1'b0}};
    localparam signed [XW-1:0] HI = (SIGNED != 0) ? (ONE <<< (W - 1)) - ONE
                                                  : (ONE <<< W) - ONE;
    localparam signed [SB+1:0] RMAX = IW + 1;     // right shifts past this are alike
    localparam signed [SB+1:0] LMAX = W + 1;      // so are left shifts past this
    localparam signed [SB+1:0] OFRAC = FRAC;
    wire signed [XW-1:0] xe = {{(XW - IW){x[IW-1]}}, x};
    wire signed [SB+1:0] s = {{2{xfrac[SB-1]}}, xfrac} - OFRAC;
    reg  signed [XW-1:0] v, rem, half;
    reg  [SB+1:0] n;
    reg up;
    always @* begin
        rem  = {XW{1'b0}};
        half = {XW{1'b0}};
        up   = 1'b0;
        if (s > 0) begin
            n    = (s > RMAX) ? RMAX : s;
            v    = xe >>> n;
            rem  = xe & ((ONE <<< n) - ONE);
            half = ONE <<< (n - 1'b1);
            case (ROUND)
                1:       up = (rem >= half);
                2:       up = (rem > half) || ((rem == half) && v[0]);
                default: up = 1'b0;
            endcase
            v = v + (up ? ONE : {XW{1'b0}});
        end else begin
            n = (-s > LMAX) ? LMAX : -s;
            v = xe <<< n;
        end
        if (v < LO)
            q = (OVERFLOW != 0) ? LO[W-1:0] : v[W-1:0];
        else if (v > HI)
            q = (OVERFLOW != 0) ? HI[W-1:0] : v[W-1:0];
        else
            q = v[W-1:0];
    end
endmodule
