// Test bench of envelope_tester.v on the vectors of `convpipe vectors`.
//
// Reads envelope_tester.stim.hex / .resp.hex with $readmemh (other paths with +STIM=...
// +RESP=...), drives every transaction, compares the cull bit and the upper bound, and
// ends with "<N> passed, <M> failed"; any failure ends in $fatal (vvp exits 1). Set the
// coefficient format (W, FRAC, SIGNED, ROUND, OVERFLOW), the perturbation-bound format
// (RW, RFRAC, RSIGNED) and the count N from manifest.json with -P, as in
// tb_coefficient_transformer.v.
//
// Stimulus word, most significant first: a11 .. a44 (W each), r (RW), tight (1).
// Response word: outside (1), upper (W).
`timescale 1ns / 1ps
module tb_envelope_tester;
    parameter W        = 48;
    parameter FRAC     = 40;
    parameter SIGNED   = 1;
    parameter ROUND    = 0;
    parameter OVERFLOW = 1;
    parameter RW       = 48;
    parameter RFRAC    = 24;
    parameter RSIGNED  = 1;
    parameter N        = 1;
    parameter SHOW     = 10;

    localparam SW = 10 * W + RW + 1;
    localparam PW = 1 + W;
    localparam M  = (N > 0) ? N : 1;

    reg [SW-1:0] stim [0:M-1];
    reg [PW-1:0] resp [0:M-1];
    reg [8*512-1:0] stim_file, resp_file;

    reg  [10*W-1:0] a;
    reg  [RW-1:0]   r;
    reg             tight;
    wire [W-1:0]    upper;
    wire            outside;

    envelope_tester #(
        .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW),
        .RW(RW), .RFRAC(RFRAC), .RSIGNED(RSIGNED)
    ) dut (
        .a(a), .r(r), .tight(tight), .upper(upper), .outside(outside)
    );

    integer k, passed, failed;
    reg ok;
    initial begin
        if (!$value$plusargs("STIM=%s", stim_file)) stim_file = "envelope_tester.stim.hex";
        if (!$value$plusargs("RESP=%s", resp_file)) resp_file = "envelope_tester.resp.hex";
        $readmemh(stim_file, stim);
        $readmemh(resp_file, resp);
        passed = 0;
        failed = 0;
        for (k = 0; k < N; k = k + 1) begin
            a     = stim[k][SW-1 -: 10*W];
            r     = stim[k][RW:1];
            tight = stim[k][0];
            #1;
            ok = 1;
            if ((^stim[k] === 1'bx) || (^resp[k] === 1'bx)) begin
                ok = 0;
                if (failed < SHOW) $display("transaction %0d: vector missing or unreadable", k);
            end else begin
                if (upper !== resp[k][W-1:0]) begin
                    if (failed < SHOW)
                        $display("transaction %0d (%0s): upper = %h, expected %h",
                                 k, tight ? "tight" : "paper", upper, resp[k][W-1:0]);
                    ok = 0;
                end
                if (outside !== resp[k][W]) begin
                    if (ok && failed < SHOW)
                        $display("transaction %0d (%0s): outside = %b, expected %b",
                                 k, tight ? "tight" : "paper", outside, resp[k][W]);
                    ok = 0;
                end
            end
            if (ok) passed = passed + 1;
            else failed = failed + 1;
        end
        $display("%0d passed, %0d failed", passed, failed);
        if (failed != 0) $fatal(1, "envelope tester: %0d mismatches", failed);
        $finish;
    end
endmodule
