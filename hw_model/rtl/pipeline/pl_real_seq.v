`timescale 1ns / 1ps
// The perturbation max unit's reference RTL (units/perturbation_max.v) in its slot
// (docs/correlate.md §Real units): LANES copies of the unit, each one tree at a time
// (2·nodes − 1 cycles from its input to its result, a new input the cycle after the
// result leaves), and a feeder that hands them the operations of the item the slot
// issues in beats of one operation per lane, a beat when every lane is idle, from the
// cycle of the issue on (nothing while the slot is held). The item is done, and the
// issue port free, in the cycle the last result of its last beat leaves: done_v /
// done_id and free, to the slot (pl_slot's EXT mode).
//
// The operations come as for pl_real_pipe: pmu_first.hex gives each tile's first line
// of pmu.stim.hex, whose words correlate writes in the unit's port order: {tight,
// nodes, mask, parents (node k at k·PB), coefficients (node k at k·10·W)}; the
// responses in pmu.resp.hex are {mask, R}. Every result is compared as it leaves (a
// bench check, reported through pl_check). Results are taken as they come.
module pl_real_seq #(
    parameter integer LANES = 1,
    parameter integer W = 48,
    parameter integer FRAC = 40,
    parameter integer SIGNED = 1,
    parameter integer ROUND = 0,
    parameter integer OVERFLOW = 1,
    parameter integer PW = 48,
    parameter integer PFRAC = 24,
    parameter integer PSIGNED = 1,
    parameter integer PROUND = 0,
    parameter integer POVERFLOW = 1,
    parameter integer NMAX = 4,
    parameter integer NB = 3,
    parameter integer PB = 6,
    parameter integer N_TILES = 1,
    parameter integer N_OPS = 1,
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
    localparam integer SW = 1 + NB + NMAX + NMAX * PB + NMAX * 10 * W;
    localparam integer RW = NMAX + PW;

    /* verilator lint_off UNUSEDSIGNAL */
    wire [31:0] first;
    /* verilator lint_on UNUSEDSIGNAL */
    pl_rom #(.W(32), .N(N_TILES), .NAME("pmu_first.hex"), .NR(1)) u_first (
        .addr(in_item[8 +: 32]), .data(first));

    // The feeder: the item being handed out, its next and end operation, the results
    // of its last beat still out, and whether that beat was its last.
    reg         f_busy, f_last;
    reg [31:0]  f_next, f_end, f_pend;
    reg [47:0]  f_id;
    wire [LN-1:0] lane_rdy, lane_out;
    reg  [LN-1:0] lane_v;
    reg  [LN*32-1:0] lane_op;
    reg  [31:0] nxt, endp, k, outs, pend;
    reg  [47:0] id;
    reg         act, beat, fin;
    integer l, m;
    // The results leaving now and whether the item's last one does (no path from the
    // slot's issue: fin reaches the slot's ready).
    always @* begin
        outs = 0;
        for (m = 0; m < LN; m = m + 1)
            if (lane_out[m]) outs = outs + 1;
        pend = f_pend - outs;
        fin = f_busy && f_last && f_pend != 0 && pend == 0;
        free = fin;
    end
    always @* begin
        nxt = f_busy ? f_next : first;
        endp = f_busy ? f_end : first + n_ops;
        id = f_busy ? f_id : in_item[40 +: 48];
        act = (f_busy || issue) && !frozen;
        beat = act && (pend == 0) && (nxt < endp) && (&lane_rdy);
        k = 0;
        lane_v = 0;
        lane_op = 0;
        for (l = 0; l < LN; l = l + 1) begin
            lane_op[l*32 +: 32] = nxt + k;
            if (beat && nxt + k < endp) begin
                lane_v[l] = 1'b1;
                k = k + 1;
            end
        end
    end
    always @(posedge clk) begin
        if (rst) begin
            f_busy <= 1'b0;
            f_last <= 1'b0;
            f_next <= 0;
            f_end <= 0;
            f_pend <= 0;
            f_id <= 0;
        end else begin
            f_pend <= pend + k;
            if (fin) begin
                f_busy <= 1'b0;
                f_last <= 1'b0;
            end else if (act) begin
                f_busy <= 1'b1;
                f_next <= nxt + k;
                f_end <= endp;
                f_id <= id;
                if (beat && nxt + k == endp) f_last <= 1'b1;
            end
        end
    end
    assign done_v = {{LN-1{1'b0}}, fin};
    assign done_id = {{(LN-1)*48{1'b0}}, f_id};

    wire [LN*SW-1:0] stim;
    wire [LN*32-1:0] out_op;
    wire [LN*RW-1:0] expect_w;
    pl_rom #(.W(SW), .N(N_OPS), .NAME("pmu.stim.hex"), .NR(LN)) u_stim (
        .addr(lane_op), .data(stim));
    pl_rom #(.W(RW), .N(N_OPS), .NAME("pmu.resp.hex"), .NR(LN)) u_resp (
        .addr(out_op), .data(expect_w));

    genvar g;
    generate
        for (g = 0; g < LN; g = g + 1) begin : g_lane
            wire [SW-1:0] s = stim[g*SW +: SW];
            wire [RW-1:0] e = expect_w[g*RW +: RW];
            wire [PW-1:0] out_r;
            wire [NMAX-1:0] out_mask;
            reg  [31:0] op;   // the operation in the lane
            perturbation_max #(
                .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW),
                .PW(PW), .PFRAC(PFRAC), .PSIGNED(PSIGNED), .PROUND(PROUND),
                .POVERFLOW(POVERFLOW), .NMAX(NMAX), .NB(NB), .PB(PB)
            ) u_unit (
                .clk(clk), .rst(rst), .in_valid(lane_v[g]), .in_ready(lane_rdy[g]),
                .in_tight(s[SW-1]), .in_nodes(s[SW-2 -: NB]),
                .in_mask(s[SW-2-NB -: NMAX]),
                .in_parents(s[NMAX*10*W +: NMAX*PB]), .in_coefs(s[NMAX*10*W-1:0]),
                .out_valid(lane_out[g]), .out_ready(1'b1), .out_r(out_r),
                .out_mask(out_mask));
            always @(posedge clk)
                if (lane_v[g]) op <= lane_op[g*32 +: 32];
            assign out_op[g*32 +: 32] = op;
            wire same = {out_mask, out_r} == (e ^ {{RW-1{1'b0}}, FLIP != 0});
`ifdef VERILATOR
            always @(posedge clk) begin
                if (!rst && lane_out[g])
                    pl_check(1, {32'd0, op}, {31'd0, same});
                if (!rst && lane_v[g] && lane_rdy[g])
                    pl_take(1, g, {32'd0, lane_op[g*32 +: 32]});
            end
`else
            // Bench check only.
            /* verilator lint_off UNUSEDSIGNAL */
            wire unused = same;
            /* verilator lint_on UNUSEDSIGNAL */
`endif
        end
    endgenerate
endmodule
