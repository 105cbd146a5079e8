// Envelope tester (eqs. 10-11) behind the valid/ready handshake of lib/pipe_shell.v:
// one base quadric's coefficients, the perturbation bound R and the variant in; the
// upper bound and the cull bit out, LATENCY cycles later, one beat every INTERVAL
// cycles at most. Formats and buses as in envelope_tester_dp.v.
`timescale 1ns / 1ps
module envelope_tester #(
    parameter W        = 48,
    parameter FRAC     = 40,
    parameter SIGNED   = 1,
    parameter ROUND    = 0,
    parameter OVERFLOW = 1,
    parameter RW       = 48,
    parameter RFRAC    = 24,
    parameter RSIGNED  = 1,
    parameter LATENCY  = 2,
    parameter INTERVAL = 1
) (
    input  wire            clk,
    input  wire            rst,
    input  wire            in_valid,
    output wire            in_ready,
    input  wire [10*W-1:0] in_coefs,
    input  wire [RW-1:0]   in_r,
    input  wire            in_tight,
    output wire            out_valid,
    input  wire            out_ready,
    output wire [W-1:0]    out_upper,
    output wire            out_outside
);
    wire [W-1:0] upper;
    wire         outside;
    envelope_tester_dp #(
        .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW),
        .RW(RW), .RFRAC(RFRAC), .RSIGNED(RSIGNED)
    ) dp (.coefs(in_coefs), .r_in(in_r), .tight(in_tight), .upper(upper), .outside(outside));
    pipe_shell #(.DW(W + 1), .LATENCY(LATENCY), .INTERVAL(INTERVAL)) shell (
        .clk(clk), .rst(rst),
        .in_valid(in_valid), .in_ready(in_ready), .in_data({outside, upper}),
        .out_valid(out_valid), .out_ready(out_ready), .out_data({out_outside, out_upper})
    );
endmodule
