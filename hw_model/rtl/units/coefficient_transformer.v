// Coefficient transformer (eq. 9) behind the valid/ready handshake of lib/pipe_shell.v:
// one quadric's coefficients over a tile and the child (i, j) in, the child's
// coefficients out, LATENCY cycles later, one beat every INTERVAL cycles at most.
// Formats and buses as in coefficient_transformer_dp.v.
`timescale 1ns / 1ps
module coefficient_transformer #(
    parameter W        = 48,
    parameter FRAC     = 40,
    parameter SIGNED   = 1,
    parameter ROUND    = 0,
    parameter OVERFLOW = 1,
    parameter LATENCY  = 2,
    parameter INTERVAL = 1
) (
    input  wire            clk,
    input  wire            rst,
    input  wire            in_valid,
    output wire            in_ready,
    input  wire [10*W-1:0] in_coefs,   // parent tile's coefficients
    input  wire            in_i,       // i = +1 (right half) when 1, -1 when 0
    input  wire            in_j,       // j = +1 (upper half) when 1, -1 when 0
    output wire            out_valid,
    input  wire            out_ready,
    output wire [10*W-1:0] out_coefs   // child's coefficients
);
    wire [10*W-1:0] child;
    coefficient_transformer_dp #(
        .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW)
    ) dp (.pa(in_coefs), .i_pos(in_i), .j_pos(in_j), .ch(child));
    pipe_shell #(.DW(10 * W), .LATENCY(LATENCY), .INTERVAL(INTERVAL)) shell (
        .clk(clk), .rst(rst),
        .in_valid(in_valid), .in_ready(in_ready), .in_data(child),
        .out_valid(out_valid), .out_ready(out_ready), .out_data(out_coefs)
    );
endmodule
