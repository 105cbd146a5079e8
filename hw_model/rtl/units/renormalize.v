// Block floating point (src/units/coefficient_transformer.rs `renormalize`): when no
// perturbation is nested (every parent is node 0), the base's ten coefficients all lie
// below 1/4 in magnitude and every live perturbation's below 1/2, the base is scaled by 4
// and the live perturbations by 2 (each a left shift that overflows in the coefficient
// format); otherwise the nodes pass unchanged. The constants 1/4 and 1/2 are the
// format's own (rounded and overflowed into it, as a literal is). Buses as in
// perturbation_max.v. Combinational.
`timescale 1ns / 1ps
module renormalize #(
    parameter W        = 48,
    parameter FRAC     = 40,
    parameter SIGNED   = 1,
    parameter ROUND    = 0,
    parameter OVERFLOW = 1,
    parameter NMAX     = 4,
    parameter PB       = 6
) (
    input  wire [NMAX*10*W-1:0] nodes_in,
    input  wire [NMAX-1:0]      mask,
    input  wire [NMAX*PB-1:0]   parents,
    output reg  [NMAX*10*W-1:0] nodes_out,
    output reg                  shifted
);
`include "fx_ops.vh"
    wire [W-1:0] quarter, half;
    fx_requant #(.IW(3), .IFRAC(2), .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND),
                 .OVERFLOW(OVERFLOW)) lit_quarter (.x(3'sd1), .q(quarter));
    fx_requant #(.IW(3), .IFRAC(1), .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND),
                 .OVERFLOW(OVERFLOW)) lit_half (.x(3'sd1), .q(half));

    // x * 2^n into the word (n = 1 or 2).
    function [W-1:0] fx_shl;
        input [W-1:0] fx_x;
        input integer fx_n;
        begin
            fx_shl = fx_fit(fx_ext(fx_x) <<< fx_n);
        end
    endfunction

    integer q, c;
    reg unnested, all_small;
    reg [W-1:0] x;
    always @* begin
        unnested = 1'b1;
        for (q = 1; q < NMAX; q = q + 1)
            if (parents[q*PB +: PB] != {PB{1'b0}}) unnested = 1'b0;
        all_small = 1'b1;
        for (q = 0; q < NMAX; q = q + 1)
            if (q == 0 || mask[q])
                for (c = 0; c < 10; c = c + 1) begin
                    x = nodes_in[(q*10 + c)*W +: W];
                    if (!(fx_ext(fx_abs(x)) < fx_ext(q == 0 ? quarter : half))) all_small = 1'b0;
                end
        shifted = unnested && all_small;
        nodes_out = nodes_in;
        if (shifted)
            for (q = 0; q < NMAX; q = q + 1)
                if (q == 0 || mask[q])
                    for (c = 0; c < 10; c = c + 1) begin
                        x = nodes_in[(q*10 + c)*W +: W];
                        nodes_out[(q*10 + c)*W +: W] = fx_shl(x, q == 0 ? 2 : 1);
                    end
    end
endmodule
