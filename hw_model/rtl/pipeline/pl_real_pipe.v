`timescale 1ns / 1ps
// A pipelined unit's reference RTL in its slot (docs/correlate.md §Real units): the
// coefficient transformer (KIND 0, units/coefficient_transformer.v) or the envelope
// tester (KIND 2, units/envelope_tester.v). LANES copies of the unit and a feeder that
// hands them the operations of the item the slot issues, in order, in beats of one
// operation per lane that the lanes take together (when all are ready: the unit's
// interval), from the cycle of the issue on (nothing while the slot is held); the issue
// port frees an interval after the item's last beat.
//
// The operations are the bit-accurate model's transactions of the frame, ordered by
// item: FIRST_HEX gives each tile's first line of STIM_HEX, the tile's operations
// follow, each a stimulus word of the unit's vectors under a flag (the MSB) that says
// whether it has one (the envelope tester's screen-extent culls take a beat and have
// none). Every result of a flagged operation is compared with RESP_HEX as it leaves (a
// bench check, reported through pl_check), and the item is done when the result of its
// last operation leaves: done_v / done_id, by lane, to the slot (pl_slot's EXT mode),
// which also learns from free that the item's last operation went in.
//
// Results are taken as they come (out_ready high): the tile's outputs wait in the
// slot until the tile leaves, as the shell's do. LAT is at least 1: a result in the
// cycle of its input would reach the slot while the slot is deciding that cycle
// (whether it holds depends on which items are ready), a loop; correlate refuses 0.
module pl_real_pipe #(
    parameter integer KIND = 0,
    parameter integer LAT = 2,
    parameter integer IV = 1,
    parameter integer LANES = 4,
    parameter integer W = 48,
    parameter integer FRAC = 40,
    parameter integer SIGNED = 1,
    parameter integer ROUND = 0,
    parameter integer OVERFLOW = 1,
    parameter integer PW = 48,       // the perturbation format (the envelope tester's R)
    parameter integer PFRAC = 24,
    parameter integer PSIGNED = 1,
    parameter FIRST_HEX = "ct_first.hex",
    parameter STIM_HEX = "ct.stim.hex",
    parameter RESP_HEX = "ct.resp.hex",
    parameter integer N_TILES = 1,
    parameter integer N_OPS = 1,
    parameter integer STIM_W = 522,
    parameter integer RESP_W = 480,
    parameter integer FLIP = 0
) (
    input  wire                 clk,
    input  wire                 rst,
    input  wire                 frozen,
    input  wire                 issue,
    /* verilator lint_off UNUSEDSIGNAL */
    input  wire [IW-1:0]        in_item,   // its id and line; not its context
    /* verilator lint_on UNUSEDSIGNAL */
    input  wire [31:0]          n_ops,
    output reg                  free,
    output wire [LANES-1:0]     done_v,
    output wire [LANES*48-1:0]  done_id
);
`include "pl_defs.vh"
    localparam integer LN = LANES;   // at least 1 (pl_unit_pipe clamps it)
    localparam integer IVL = IV < 1 ? 1 : IV;
    localparam integer TW = 2 + 48 + 32;   // tag: has vector, last, item id, operation

    // The issued tile's first operation.
    /* verilator lint_off UNUSEDSIGNAL */
    wire [31:0] first;
    /* verilator lint_on UNUSEDSIGNAL */
    pl_rom #(.W(32), .N(N_TILES), .NAME(FIRST_HEX), .NR(1)) u_first (
        .addr(in_item[8 +: 32]), .data(first));

    // The feeder: the item being handed out, its next and end operation, and after its
    // last beat the cycles until the lanes take the next (the interval).
    reg         f_busy;
    reg [31:0]  f_next, f_end, f_wait;
    reg [47:0]  f_id;
    wire [LN-1:0] lane_rdy;
    reg  [LN-1:0] lane_v;
    reg  [LN*32-1:0] lane_op;
    reg  [LN-1:0] lane_last;
    reg  [31:0] nxt, endp, k;
    reg  [47:0] id;
    reg         act, beat;
    integer l;
    always @* begin
        nxt = f_busy ? f_next : first;
        endp = f_busy ? f_end : first + n_ops;
        id = f_busy ? f_id : in_item[40 +: 48];
        act = (f_busy || issue) && !frozen;
        beat = act && (f_wait == 0) && (nxt < endp) && (&lane_rdy);
        k = 0;
        lane_v = 0;
        lane_op = 0;
        lane_last = 0;
        for (l = 0; l < LN; l = l + 1) begin
            lane_op[l*32 +: 32] = nxt + k;
            if (beat && nxt + k < endp) begin
                lane_v[l] = 1'b1;
                lane_last[l] = (nxt + k + 1 == endp);
                k = k + 1;
            end
        end
        // The port frees an interval after the last beat: with it (interval 1), or at
        // the end of the wait.
        free = act && ((beat && nxt + k == endp && IVL == 1) || f_wait == 1);
    end
    always @(posedge clk) begin
        if (rst) begin
            f_busy <= 1'b0;
            f_next <= 0;
            f_end <= 0;
            f_wait <= 0;
            f_id <= 0;
        end else if (act) begin
            f_busy <= !free;
            f_next <= nxt + k;
            f_end <= endp;
            f_id <= id;
            if (f_wait != 0) f_wait <= f_wait - 1;
            else if (beat && nxt + k == endp && IVL > 1) f_wait <= IVL - 1;
        end
    end

    // The operations' stimuli and the responses expected of them.
    wire [LN*STIM_W-1:0] stim;
    wire [LN*32-1:0] out_op;
    wire [LN*RESP_W-1:0] expect_w;
    pl_rom #(.W(STIM_W), .N(N_OPS), .NAME(STIM_HEX), .NR(LN)) u_stim (
        .addr(lane_op), .data(stim));
    pl_rom #(.W(RESP_W), .N(N_OPS), .NAME(RESP_HEX), .NR(LN)) u_resp (
        .addr(out_op), .data(expect_w));

    genvar g;
    generate
        for (g = 0; g < LN; g = g + 1) begin : g_lane
            // The stimulus word: {has vector, the unit's vector word}; the unit takes its
            // ports from the low bits (CT: {i, j, a11 .. a44}; ET: {a11 .. a44, r,
            // tight}).
            /* verilator lint_off UNUSEDSIGNAL */
            wire [STIM_W-1:0] s = stim[g*STIM_W +: STIM_W];
            wire [RESP_W-1:0] e = expect_w[g*RESP_W +: RESP_W];
            wire tag_valid;   // the tag shell moves with the unit: its valid is the unit's
            /* verilator lint_on UNUSEDSIGNAL */
            wire out_valid, same;
            wire [TW-1:0] tag;
            if (KIND == 0) begin : g_ct
                wire [10*W-1:0] out_coefs;
                coefficient_transformer #(
                    .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW),
                    .LATENCY(LAT), .INTERVAL(IVL)
                ) u_unit (
                    .clk(clk), .rst(rst), .in_valid(lane_v[g]), .in_ready(lane_rdy[g]),
                    .in_coefs(s[10*W-1:0]), .in_i(s[10*W+1]), .in_j(s[10*W]),
                    .out_valid(out_valid), .out_ready(1'b1), .out_coefs(out_coefs));
                assign same = out_coefs == (e[10*W-1:0] ^ {{10*W-1{1'b0}}, FLIP != 0});
            end else begin : g_et
                wire [W-1:0] out_upper;
                wire out_outside;
                envelope_tester #(
                    .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW),
                    .RW(PW), .RFRAC(PFRAC), .RSIGNED(PSIGNED), .LATENCY(LAT), .INTERVAL(IVL)
                ) u_unit (
                    .clk(clk), .rst(rst), .in_valid(lane_v[g]), .in_ready(lane_rdy[g]),
                    .in_coefs(s[PW+1 +: 10*W]), .in_r(s[1 +: PW]), .in_tight(s[0]),
                    .out_valid(out_valid), .out_ready(1'b1), .out_upper(out_upper),
                    .out_outside(out_outside));
                assign same = {out_outside, out_upper}
                              == (e[W:0] ^ {{W{1'b0}}, FLIP != 0});
            end
            // The operation's tag (whether it has a vector, the last of its item, the item,
            // its line), through a shell of the unit's own timing.
            /* verilator lint_off PINCONNECTEMPTY */
            pipe_shell #(.DW(TW), .LATENCY(LAT), .INTERVAL(IVL)) u_tag (
                .clk(clk), .rst(rst), .in_valid(lane_v[g]), .in_ready(),
                .in_data({s[STIM_W-1], lane_last[g], id, lane_op[g*32 +: 32]}),
                .out_valid(tag_valid), .out_ready(1'b1), .out_data(tag));
            /* verilator lint_on PINCONNECTEMPTY */
            assign out_op[g*32 +: 32] = tag[31:0];
            assign done_v[g] = out_valid && tag[TW-2];
            assign done_id[g*48 +: 48] = tag[32 +: 48];
`ifdef VERILATOR
            always @(posedge clk) begin
                if (!rst && out_valid && tag[TW-1])
                    pl_check(KIND, {32'd0, tag[31:0]}, {31'd0, same});
                if (!rst && lane_v[g] && lane_rdy[g] && s[STIM_W-1])
                    pl_take(KIND, g, {32'd0, lane_op[g*32 +: 32]});
            end
`endif
        end
    endgenerate
endmodule
