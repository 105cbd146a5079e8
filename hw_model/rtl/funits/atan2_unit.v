// Four-quadrant arctangent by CORDIC vectoring (src/arith/funits.rs CordicKernel,
// src/arith/fixed.rs `atan2`): both operands scaled by one power of two so that the
// larger has 61 significant bits (60 fractional bits, the smaller truncated), a vector
// with x < 0 first turned by -+pi/2 into the right half-plane, ITERATIONS rotations by
// +-atan(2^-i) toward y = 0 (each shift truncating), the angle clamped to [-pi, pi] and
// rounded into the output format; atan2(0, 0) = 0. The angles are the memory image
// ANGLES_FILE (ITERATIONS words, 60 fractional bits, `<unit>.angles.mem.hex`), pi and
// pi/2 the image CONSTS_FILE (2 words, `<unit>.consts.mem.hex`). Both operands are in the
// operand format.
//
// Pipelining: with STAGE_ITERS = k > 0 a register stage follows the pre-rotation and
// every k rotations (the last group may be shorter): STAGES = 1 + ceil(ITERATIONS / k)
// stages, all advancing together while the last one is empty or lib/pipe_shell.v (its
// LATENCY output registers, INTERVAL) takes its beat. A result appears STAGES + LATENCY
// cycles after its operands were taken. STAGE_ITERS = 0: a combinational datapath
// (STAGES = 0) behind the shell.
`timescale 1ns / 1ps
module atan2_unit #(
    parameter W            = 64,
    parameter FRAC         = 32,
    parameter SIGNED       = 1,
    parameter ROUND        = 0,
    parameter OVERFLOW     = 1,
    parameter OW           = 64,
    parameter OFRAC        = 32,
    parameter OSIGNED      = 1,
    parameter OROUND       = 0,
    parameter OOVERFLOW    = 1,
    parameter ITERATIONS   = 40,
    parameter STAGE_ITERS  = 8,   // rotations per register stage (0: combinational)
    parameter ANGLES_WORDS = 40,
    parameter ANGLES_FILE  = "atan2.angles.mem.hex",
    parameter CONSTS_WORDS = 2,
    parameter CONSTS_FILE  = "atan2.consts.mem.hex",
    parameter LATENCY      = 1,
    parameter INTERVAL     = 1
) (
    input  wire          clk,
    input  wire          rst,
    input  wire          in_valid,
    output wire          in_ready,
    input  wire [W-1:0]  in_y,
    input  wire [W-1:0]  in_x,
    output wire          out_valid,
    input  wire          out_ready,
    output wire [OW-1:0] out_atan2
);
    /* verilator lint_off UNUSEDPARAM */
    localparam DOC_FMT = FRAC + ROUND + OVERFLOW;   // the scale cancels; only read
    /* verilator lint_on UNUSEDPARAM */
    reg [63:0] angles [0:ANGLES_WORDS-1];
    reg [63:0] consts [0:CONSTS_WORDS-1];
    // The image named by +ANGLES_FILE=path when a simulation is given one, else
    // ANGLES_FILE (always, in synthesis).
`ifndef SYNTHESIS
    reg [8*1024-1:0] angles_path;
    initial begin
        if ($value$plusargs("ANGLES_FILE=%s", angles_path))
            $readmemh(angles_path, angles);
        else
            $readmemh(ANGLES_FILE, angles);
    end
`else
    initial $readmemh(ANGLES_FILE, angles);
`endif
    // The image named by +CONSTS_FILE=path when a simulation is given one, else
    // CONSTS_FILE (always, in synthesis).
`ifndef SYNTHESIS
    reg [8*1024-1:0] consts_path;
    initial begin
        if ($value$plusargs("CONSTS_FILE=%s", consts_path))
            $readmemh(consts_path, consts);
        else
            $readmemh(CONSTS_FILE, consts);
    end
`else
    initial $readmemh(CONSTS_FILE, consts);
`endif
    wire signed [63:0] pi      = consts[0];
    wire signed [63:0] half_pi = consts[1];

    // Operands as exact integers, and the bit length of the larger magnitude.
    wire signed [65:0] yr = {{(66 - W){(SIGNED != 0) & in_y[W-1]}}, in_y};
    wire signed [65:0] xr = {{(66 - W){(SIGNED != 0) & in_x[W-1]}}, in_x};
    wire [65:0] ya = yr[65] ? -yr : yr;
    wire [65:0] xa = xr[65] ? -xr : xr;
    wire [65:0] big = ya | xa;                  // same bit length as the larger
    reg  [6:0]  bl;
    integer b;
    always @* begin
        bl = 7'd0;
        for (b = 0; b < 66; b = b + 1)
            if (big[b]) bl = b[6:0] + 7'd1;
    end
    // k = 60 - bl: shift left by k, or right (arithmetic, truncating) by -k.
    wire signed [65:0] ys = (bl <= 7'd60) ? (yr <<< (7'd60 - bl)) : (yr >>> (bl - 7'd60));
    wire signed [65:0] xs = (bl <= 7'd60) ? (xr <<< (7'd60 - bl)) : (xr >>> (bl - 7'd60));

    // Quadrant pre-rotation.
    wire signed [65:0] x0 = !xs[65] ? xs : (!ys[65] ? ys : -ys);
    wire signed [65:0] y0 = !xs[65] ? ys : (!ys[65] ? -xs : xs);
    wire signed [65:0] z0 = !xs[65] ? 66'sd0
                          : (!ys[65] ? {{2{half_pi[63]}}, half_pi} : -{{2{half_pi[63]}}, half_pi});

    wire both_zero = (in_y == {W{1'b0}}) && (in_x == {W{1'b0}});

    // The register stages (none with STAGE_ITERS = 0): each holds x, y, z, atan2(0, 0)'s
    // flag and a valid bit; `adv` moves every stage on at once.
    localparam PIPED = (STAGE_ITERS > 0) ? 1 : 0;
    wire adv;
    wire signed [65:0] xh, yh, zh;        // after the pre-rotation (and its register)
    wire               zh_zero, vh;
    generate
        if (PIPED != 0) begin : head_reg
            reg signed [65:0] x_r, y_r, z_r;
            reg               zero_r, v_r;
            always @(posedge clk) begin
                if (rst)
                    v_r <= 1'b0;
                else if (adv)
                    v_r <= in_valid;
            end
            always @(posedge clk) begin
                if (adv) begin
                    x_r <= x0;
                    y_r <= y0;
                    z_r <= z0;
                    zero_r <= both_zero;
                end
            end
            assign {xh, yh, zh, zh_zero, vh} = {x_r, y_r, z_r, zero_r, v_r};
        end else begin : head_comb
            assign {xh, yh, zh, zh_zero, vh} = {x0, y0, z0, both_zero, in_valid};
        end
    endgenerate

    wire signed [65:0] z_n;               // the angle after the last rotation
    wire               z_zero, v_n;       // its flag and valid bit
    genvar g;
    /* verilator lint_off UNUSEDSIGNAL */
    generate
        for (g = 0; g < ITERATIONS; g = g + 1) begin : step
            wire signed [65:0] xi, yi, zi, xo, yo, zo, xq, yq, zq;
            wire               fi, vi, fq, vq;
            if (g == 0) begin : head
                assign {xi, yi, zi, fi, vi} = {xh, yh, zh, zh_zero, vh};
            end else begin : link
                assign {xi, yi, zi, fi, vi} = {step[g-1].xq, step[g-1].yq, step[g-1].zq,
                                               step[g-1].fq, step[g-1].vq};
            end
            wire               neg = yi[65];
            wire signed [65:0] dx  = yi >>> g;
            wire signed [65:0] dy  = xi >>> g;
            wire signed [63:0] a64 = angles[g];
            wire signed [65:0] a   = {{2{a64[63]}}, a64};
            assign xo = neg ? xi - dx : xi + dx;
            assign yo = neg ? yi + dy : yi - dy;
            assign zo = neg ? zi - a  : zi + a;
            if ((PIPED != 0) && (((g + 1) % (PIPED != 0 ? STAGE_ITERS : 1) == 0)
                                 || (g == ITERATIONS - 1))) begin : stage
                reg signed [65:0] x_r, y_r, z_r;
                reg               f_r, v_r;
                always @(posedge clk) begin
                    if (rst)
                        v_r <= 1'b0;
                    else if (adv)
                        v_r <= vi;
                end
                always @(posedge clk) begin
                    if (adv) begin
                        x_r <= xo;
                        y_r <= yo;
                        z_r <= zo;
                        f_r <= fi;
                    end
                end
                assign {xq, yq, zq, fq, vq} = {x_r, y_r, z_r, f_r, v_r};
            end else begin : comb
                assign {xq, yq, zq, fq, vq} = {xo, yo, zo, fi, vi};
            end
        end
        assign {z_n, z_zero, v_n} = {step[ITERATIONS-1].zq, step[ITERATIONS-1].fq,
                                     step[ITERATIONS-1].vq};
    endgenerate
    /* verilator lint_on UNUSEDSIGNAL */   // the last x and y
    wire signed [65:0] pi66 = {{2{pi[63]}}, pi};
    wire signed [65:0] zc = (z_n > pi66) ? pi66
                          : ((z_n < -pi66) ? -pi66 : z_n);

    wire [OW-1:0] q;
    fx_requant #(.IW(66), .IFRAC(60), .W(OW), .FRAC(OFRAC), .SIGNED(OSIGNED),
                 .ROUND(OROUND), .OVERFLOW(OOVERFLOW)) fit (.x(zc), .q(q));
    wire [OW-1:0] result = z_zero ? {OW{1'b0}} : q;

    wire shell_ready;
    assign adv      = !v_n || shell_ready;
    assign in_ready = (PIPED != 0) ? adv : shell_ready;
    pipe_shell #(.DW(OW), .LATENCY(LATENCY), .INTERVAL(INTERVAL)) shell (
        .clk(clk), .rst(rst),
        .in_valid(v_n), .in_ready(shell_ready), .in_data(result),
        .out_valid(out_valid), .out_ready(out_ready), .out_data(out_atan2)
    );
endmodule
