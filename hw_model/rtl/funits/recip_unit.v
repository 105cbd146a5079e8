// Reciprocal unit (src/arith/funits.rs RecipKernel, src/arith/fixed.rs `recip`): the
// operand's magnitude normalised by its leading-zero count to m in [1/2, 1), a table
// entry addressed by the TABLE_BITS bits after the leading one, ITERATIONS
// Newton-Raphson steps y <- y (2 - m y) (each product truncated, 62 fractional bits),
// the operand's sign, and the result rounded into the output format. 1/0 gives the output
// format's largest value. The table is the memory image TABLE_FILE (2^TABLE_BITS words of
// 64 bits, `<unit>.table.mem.hex` written by convpipe). The datapath is combinational,
// behind lib/pipe_shell.v's handshake (LATENCY, INTERVAL).
`timescale 1ns / 1ps
module recip_unit #(
    parameter W           = 64,  // operand format
    parameter FRAC        = 32,
    parameter SIGNED      = 1,
    parameter ROUND       = 0,
    parameter OVERFLOW    = 1,
    parameter OW          = 64,  // output format
    parameter OFRAC       = 32,
    parameter OSIGNED     = 1,
    parameter OROUND      = 0,
    parameter OOVERFLOW   = 1,
    parameter TABLE_BITS  = 8,
    parameter ITERATIONS  = 2,
    parameter TABLE_WORDS = 256,
    parameter TABLE_FILE  = "recip.table.mem.hex",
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
    output wire [OW-1:0] out_recip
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

    wire         neg = (SIGNED != 0) && in_x[W-1];
    wire [64:0]  xe  = {{(65 - W){neg}}, in_x};
    /* verilator lint_off UNUSEDSIGNAL */
    wire [64:0]  mag65 = neg ? -xe : xe;      // |x| <= 2^63: bit 64 is 0
    /* verilator lint_on UNUSEDSIGNAL */
    wire [63:0]  mag = mag65[63:0];
    reg  [6:0]   lz;
    integer b;
    always @* begin
        lz = 7'd64;
        for (b = 0; b < 64; b = b + 1)
            if (mag[b]) lz = 7'd63 - b[6:0];
    end
    wire [63:0]  m = mag << lz[5:0];
    wire [TABLE_BITS-1:0] idx = m[62 -: TABLE_BITS];

    // Newton-Raphson, unrolled: y_{k+1} = (y_k (2^63 - (m y_k >> 64))) >> 62, truncated.
    wire [63:0] y0 = table_rom[idx];
    wire [63:0] y_n;                       // after the last iteration
    genvar g;
    /* verilator lint_off UNUSEDSIGNAL */
    generate
        for (g = 0; g < ITERATIONS; g = g + 1) begin : nr
            wire [63:0] yi, yo;
            if (g == 0) begin : head
                assign yi = y0;
            end else begin : link
                assign yi = nr[g-1].yo;
            end
            wire [127:0] my = {64'd0, m} * {64'd0, yi};
            wire [63:0]  c  = 64'h8000_0000_0000_0000 - my[127:64];
            wire [127:0] yc = {64'd0, yi} * {64'd0, c};
            assign yo = yc[125:62];
        end
        if (ITERATIONS == 0) begin : no_nr
            assign y_n = y0;
        end else begin : last_nr
            assign y_n = nr[ITERATIONS-1].yo;
        end
    endgenerate
    /* verilator lint_on UNUSEDSIGNAL */

    // 1/|x| = y 2^-62 2^-(64 - lz - FRAC): the result's fractional bits.
    localparam signed [11:0] FRAC12 = FRAC;
    wire signed [11:0] f = 12'sd126 - $signed({5'd0, lz}) - FRAC12;
    wire signed [65:0] yv = neg ? -$signed({2'b00, y_n}) : $signed({2'b00, y_n});
    wire [OW-1:0] q;
    fx_requant_var #(.IW(66), .SB(12), .W(OW), .FRAC(OFRAC), .SIGNED(OSIGNED),
                     .ROUND(OROUND), .OVERFLOW(OOVERFLOW)) fit (.x(yv), .xfrac(f), .q(q));
    localparam [OW-1:0] OMAX = (OSIGNED != 0) ? {1'b0, {(OW - 1){1'b1}}} : {OW{1'b1}};
    wire [OW-1:0] result = (in_x == {W{1'b0}}) ? OMAX : q;

    pipe_shell #(.DW(OW), .LATENCY(LATENCY), .INTERVAL(INTERVAL)) shell (
        .clk(clk), .rst(rst),
        .in_valid(in_valid), .in_ready(in_ready), .in_data(result),
        .out_valid(out_valid), .out_ready(out_ready), .out_data(out_recip)
    );
endmodule
