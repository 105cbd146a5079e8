// Test bench of coefficient_transformer.v on the vectors of `convpipe vectors`.
//
// Reads coefficient_transformer.stim.hex / .resp.hex with $readmemh (other paths with
// +STIM=... +RESP=...), drives every transaction, compares all ten output coefficients,
// and ends with "<N> passed, <M> failed"; any failure ends in $fatal (vvp exits 1).
// Set the format and the count from manifest.json, e.g.
//   iverilog -g2005 -I hw_model/rtl -Ptb_coefficient_transformer.W=48 \
//     -Ptb_coefficient_transformer.N=20441 -o ct.vvp \
//     hw_model/rtl/coefficient_transformer.v hw_model/rtl/tb_coefficient_transformer.v
//   vvp -n ct.vvp +STIM=out/coefficient_transformer.stim.hex +RESP=out/coefficient_transformer.resp.hex
//
// Stimulus word, most significant first: level (8), tx (16), ty (16), i (1), j (1),
// a11 .. a44 (W each). Response word: a11 .. a44 (W each).
`timescale 1ns / 1ps
module tb_coefficient_transformer;
    parameter W        = 48;
    parameter FRAC     = 40;
    parameter SIGNED   = 1;
    parameter ROUND    = 0;
    parameter OVERFLOW = 1;
    parameter N        = 1;    // transactions (manifest: count)
    parameter SHOW     = 10;   // mismatches printed in full

    localparam SW = 8 + 16 + 16 + 2 + 10 * W;
    localparam RW = 10 * W;
    localparam M  = (N > 0) ? N : 1;

    reg [SW-1:0] stim [0:M-1];
    reg [RW-1:0] resp [0:M-1];
    reg [8*512-1:0] stim_file, resp_file;

    reg  [10*W-1:0] a;
    reg             i_pos, j_pos;
    wire [10*W-1:0] c;

    coefficient_transformer #(
        .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW)
    ) dut (
        .a(a), .i_pos(i_pos), .j_pos(j_pos), .c(c)
    );

    function [8*3-1:0] coef_name;
        input integer q;
        case (q)
            0: coef_name = "a11"; 1: coef_name = "a22"; 2: coef_name = "a33";
            3: coef_name = "a12"; 4: coef_name = "a13"; 5: coef_name = "a23";
            6: coef_name = "a14"; 7: coef_name = "a24"; 8: coef_name = "a34";
            default: coef_name = "a44";
        endcase
    endfunction

    integer k, q, passed, failed;
    reg ok;
    initial begin
        if (!$value$plusargs("STIM=%s", stim_file)) stim_file = "coefficient_transformer.stim.hex";
        if (!$value$plusargs("RESP=%s", resp_file)) resp_file = "coefficient_transformer.resp.hex";
        $readmemh(stim_file, stim);
        $readmemh(resp_file, resp);
        passed = 0;
        failed = 0;
        for (k = 0; k < N; k = k + 1) begin
            a     = stim[k][10*W-1:0];
            j_pos = stim[k][10*W];
            i_pos = stim[k][10*W+1];
            #1;
            ok = 1;
            if ((^stim[k] === 1'bx) || (^resp[k] === 1'bx)) begin
                ok = 0;
                if (failed < SHOW) $display("transaction %0d: vector missing or unreadable", k);
            end else begin
                for (q = 0; q < 10; q = q + 1) begin
                    if (c[(9-q)*W +: W] !== resp[k][(9-q)*W +: W]) begin
                        if (ok && failed < SHOW)
                            $display("transaction %0d (level %0d, tile %0d,%0d, child %0s,%0s): %0s = %h, expected %h",
                                     k, stim[k][SW-1 -: 8], stim[k][SW-9 -: 16], stim[k][SW-25 -: 16],
                                     i_pos ? "+1" : "-1", j_pos ? "+1" : "-1", coef_name(q),
                                     c[(9-q)*W +: W], resp[k][(9-q)*W +: W]);
                        ok = 0;
                    end
                end
            end
            if (ok) passed = passed + 1;
            else failed = failed + 1;
        end
        $display("%0d passed, %0d failed", passed, failed);
        if (failed != 0) $fatal(1, "coefficient transformer: %0d mismatches", failed);
        $finish;
    end
endmodule
