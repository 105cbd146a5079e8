// Square-root and reciprocal-square-root unit (src/arith/funits.rs RsqrtKernel,
// src/arith/fixed.rs `sqrt` and `rsqrt`): the operand normalised by its leading-zero
// count to d = dm / 2^65 in [1/4, 1) with an even exponent, a table entry addressed by
// the top TABLE_BITS bits of dm (from 2^(TABLE_BITS-2)), ITERATIONS Newton-Raphson steps
// r <- r (3 - d r^2) / 2 (each product truncated), sqrt(d) = d r; both rounded into the
// output format. An operand <= 0 gives sqrt 0 and rsqrt the output format's largest
// value. The table is the memory image TABLE_FILE (3 * 2^(TABLE_BITS-2) words of 64 bits,
// `<unit>.table.mem.hex`). Combinational, behind lib/pipe_shell.v's handshake.
`timescale 1ns / 1ps
module sqrt_unit #(
    parameter W           = 64,
    parameter FRAC        = 32,
    parameter SIGNED      = 1,
    parameter ROUND       = 0,
    parameter OVERFLOW    = 1,
    parameter OW          = 64,
    parameter OFRAC       = 32,
    parameter OSIGNED     = 1,
    parameter OROUND      = 0,
    parameter OOVERFLOW   = 1,
    parameter TABLE_BITS  = 8,
    parameter ITERATIONS  = 2,
    parameter TABLE_WORDS = 192,
    parameter TABLE_FILE  = "sqrt.table.mem.hex",
    parameter LATENCY     = 1,
    parameter INTERVAL    = 1
) (
    input  wire          clk,
    input  wire          rst,
    input  wire          in_valid,
    output wire          in_ready,
    input  wire [W-1:0]  in_x,
    output wire          out_valid,
    input  wire          out_ready,
    output wire [OW-1:0] out_sqrt,
    output wire [OW-1:0] out_rsqrt
);
    /* verilator lint_off UNUSEDPARAM */
    localparam DOC_ROUND = ROUND + OVERFLOW;   // the operand is only read
    /* verilator lint_on UNUSEDPARAM */
    reg [63:0] table_rom [0:TABLE_WORDS-1];
    // The image named by +TABLE_FILE=path when a simulation is given one, else
    // TABLE_FILE (always, in synthesis).
`ifndef SYNTHESIS
    reg [8*1024-1:0] table_path;
    initial begin
        if ($value$plusargs("TABLE_FILE=%s", table_path))
            $readmemh(table_path, table_rom);
        else
            $readmemh(TABLE_FILE, table_rom);
    end
`else
    initial $readmemh(TABLE_FILE, table_rom);
`endif

    wire         neg  = (SIGNED != 0) && in_x[W-1];
    wire         zero = (in_x == {W{1'b0}});
    wire [63:0]  xu   = {{(64 - W){1'b0}}, in_x};
    reg  [6:0]   lz;
    integer b;
    always @* begin
        lz = 7'd64;
        for (b = 0; b < 64; b = b + 1)
            if (xu[b]) lz = 7'd63 - b[6:0];
    end
    wire [63:0] m = xu << lz[5:0];
    // e = 64 - lz - FRAC; an odd e takes one more and keeps m, an even one doubles m.
    localparam signed [11:0] FRAC12 = FRAC;
    wire signed [11:0] e0 = 12'sd64 - $signed({5'd0, lz}) - FRAC12;
    wire               odd = e0[0];
    wire signed [11:0] e  = odd ? e0 + 12'sd1 : e0;
    wire [64:0]        dm = odd ? {1'b0, m} : {m, 1'b0};
    wire [TABLE_BITS-1:0] top = dm[64 -: TABLE_BITS];
    wire [TABLE_BITS-1:0] idx = top - (1 << (TABLE_BITS - 2));

    // Newton-Raphson, unrolled (every product truncated as the kernel does):
    //   r2 = r r >> 64,  dr2 = (dm r2 mod 2^128) >> 63,  c = max(3 2^62 - dr2, 0),
    //   r <- (r c) >> 63.
    wire [63:0] r0 = table_rom[idx];
    wire [63:0] r_n;                       // after the last iteration
    genvar g;
    /* verilator lint_off UNUSEDSIGNAL */
    generate
        for (g = 0; g < ITERATIONS; g = g + 1) begin : nr
            wire [63:0] ri, ro;
            if (g == 0) begin : head
                assign ri = r0;
            end else begin : link
                assign ri = nr[g-1].ro;
            end
            wire [127:0] rr  = {64'd0, ri} * {64'd0, ri};
            wire [63:0]  r2  = rr[127:64];
            wire [128:0] dr  = {64'd0, dm} * {65'd0, r2};
            wire [64:0]  dr2 = dr[127:63];
            wire [64:0]  three = 65'h0_C000_0000_0000_0000;
            wire [64:0]  c   = (dr2 < three) ? three - dr2 : 65'd0;
            wire [127:0] rc  = {64'd0, ri} * {64'd0, c[63:0]};
            assign ro = rc[126:63];
        end
        if (ITERATIONS == 0) begin : no_nr
            assign r_n = r0;
        end else begin : last_nr
            assign r_n = nr[ITERATIONS-1].ro;
        end
    endgenerate
    wire [128:0] ds = {64'd0, dm} * {65'd0, r_n};
    /* verilator lint_on UNUSEDSIGNAL */
    wire [63:0]  s  = {1'b0, ds[127:65]};

    // rsqrt = r 2^-(62 + e/2), sqrt = s 2^-(62 - e/2).
    wire signed [11:0] half_e = e >>> 1;
    wire [OW-1:0] q_r, q_s;
    fx_requant_var #(.IW(66), .SB(12), .W(OW), .FRAC(OFRAC), .SIGNED(OSIGNED),
                     .ROUND(OROUND), .OVERFLOW(OOVERFLOW))
        fit_r (.x({2'b00, r_n}), .xfrac(12'sd62 + half_e), .q(q_r));
    fx_requant_var #(.IW(66), .SB(12), .W(OW), .FRAC(OFRAC), .SIGNED(OSIGNED),
                     .ROUND(OROUND), .OVERFLOW(OOVERFLOW))
        fit_s (.x({2'b00, s}), .xfrac(12'sd62 - half_e), .q(q_s));
    localparam [OW-1:0] OMAX = (OSIGNED != 0) ? {1'b0, {(OW - 1){1'b1}}} : {OW{1'b1}};
    wire positive = !neg && !zero;
    wire [2*OW-1:0] result = {positive ? q_s : {OW{1'b0}}, positive ? q_r : OMAX};

    pipe_shell #(.DW(2 * OW), .LATENCY(LATENCY), .INTERVAL(INTERVAL)) shell (
        .clk(clk), .rst(rst),
        .in_valid(in_valid), .in_ready(in_ready), .in_data(result),
        .out_valid(out_valid), .out_ready(out_ready), .out_data({out_sqrt, out_rsqrt})
    );
endmodule
