`timescale 1ns / 1ps
// The binary-depth unit's reference RTL (units/binary_depth.v) in its slot
// (docs/correlate.md §Real units): LANES copies of the unit, each a sequential search
// at a time, and a lane per pixel: the pixel the slot issues goes to the lowest free
// lane, which runs its searches one after the other (nothing new while the slot is
// held); the pixel is done in the cycle its last search's result leaves (a pixel
// without searches the cycle after its issue): done_v / done_id, by lane, to the slot
// (pl_slot's EXT mode). The issue port is free while a lane will be free.
//
// bdu_first.hex gives each pixel's {count, first} line of bdu.stim.hex, whose words
// correlate writes in the unit's port order ({within, tight, levels, leaf_lo, leaf_hi,
// nodes, mask, parents, coefficients}); bdu.resp.hex holds {found, first, last}. Every
// result is compared as it leaves (a bench check, reported through pl_check).
module pl_real_bdu #(
    parameter integer LANES = 2,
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
    parameter integer NMAX = 1,
    parameter integer NB = 1,
    parameter integer PB = 6,
    parameter integer LEVELS = 12,
    parameter integer LB = 8,
    parameter integer RENORM = 0,
    parameter integer N_PIXELS = 1,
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
    output reg                  free,
    output wire [LANES-1:0]     done_v,
    output wire [LANES*48-1:0]  done_id
);
`include "pl_defs.vh"
    localparam integer LN = LANES;   // at least 1 (pl_unit_bdu clamps it)
    localparam integer SW = 2 + LB + 2 * LEVELS + NB + NMAX + NMAX * PB + NMAX * 10 * W;
    localparam integer RW = 1 + 2 * LEVELS;

    // The issued pixel's searches: {count, first}.
    wire [63:0] cf;
    pl_rom #(.W(64), .N(N_PIXELS), .NAME("bdu_first.hex"), .NR(1)) u_first (
        .addr(in_item[8 +: 32]), .data(cf));

    reg  [LN-1:0]    busy, inflight;
    reg  [31:0]      nxt  [0:LN-1];
    reg  [31:0]      endp [0:LN-1];
    reg  [31:0]      op   [0:LN-1];
    reg  [47:0]      pid  [0:LN-1];
    wire [LN-1:0]    lane_rdy, lane_out;
    reg  [LN-1:0]    lane_v, fin, take;
    reg  [LN*32-1:0] lane_op, out_op;
    integer l, m, nfree;
    reg assigned;
    // The lanes' searches (no path from the slot's issue: fin reaches the slot's ready).
    always @* begin
        lane_v = 0;
        fin = 0;
        lane_op = 0;
        out_op = 0;
        for (l = 0; l < LN; l = l + 1) begin
            lane_op[l*32 +: 32] = nxt[l];
            out_op[l*32 +: 32] = op[l];
            // Feed the lane's next search while it is idle.
            lane_v[l] = busy[l] && !inflight[l] && nxt[l] < endp[l] && lane_rdy[l] && !frozen;
            // The pixel's last search leaves, or it had none.
            fin[l] = busy[l] && (inflight[l] ? lane_out[l] && nxt[l] == endp[l]
                                             : nxt[l] == endp[l]);
        end
    end
    // The issued pixel to the lowest free lane; the port is free while a lane will be.
    always @* begin
        take = 0;
        assigned = 0;
        nfree = 0;
        for (m = 0; m < LN; m = m + 1) begin
            if (!busy[m] && issue && !assigned) begin
                take[m] = 1'b1;
                assigned = 1'b1;
            end
            if ((!busy[m] && !take[m]) || fin[m]) nfree = nfree + 1;
        end
        free = nfree > 0;
    end
    always @(posedge clk) begin
        for (l = 0; l < LN; l = l + 1) begin
            if (rst) begin
                busy[l] <= 1'b0;
                inflight[l] <= 1'b0;
                nxt[l] <= 0;
                endp[l] <= 0;
                op[l] <= 0;
                pid[l] <= 0;
            end else begin
                if (take[l]) begin
                    busy[l] <= 1'b1;
                    nxt[l] <= cf[31:0];
                    endp[l] <= cf[31:0] + cf[63:32];
                    pid[l] <= in_item[40 +: 48];
                end else if (fin[l]) begin
                    busy[l] <= 1'b0;
                end
                if (lane_v[l]) begin
                    inflight[l] <= 1'b1;
                    op[l] <= nxt[l];
                    nxt[l] <= nxt[l] + 1;
                end else if (lane_out[l]) begin
                    inflight[l] <= 1'b0;
                end
            end
        end
    end

    wire [LN*SW-1:0] stim;
    wire [LN*RW-1:0] expect_w;
    pl_rom #(.W(SW), .N(N_OPS), .NAME("bdu.stim.hex"), .NR(LN)) u_stim (
        .addr(lane_op), .data(stim));
    pl_rom #(.W(RW), .N(N_OPS), .NAME("bdu.resp.hex"), .NR(LN)) u_resp (
        .addr(out_op), .data(expect_w));

    genvar g;
    generate
        for (g = 0; g < LN; g = g + 1) begin : g_lane
            wire [SW-1:0] s = stim[g*SW +: SW];
            wire [RW-1:0] e = expect_w[g*RW +: RW];
            wire out_found;
            wire [LEVELS-1:0] out_first, out_last;
            localparam integer CB = NMAX * 10 * W;
            localparam integer PBB = CB + NMAX * PB;
            localparam integer MB = PBB + NMAX;
            localparam integer NBB = MB + NB;
            localparam integer HB = NBB + LEVELS;
            localparam integer LOB = HB + LEVELS;
            localparam integer LVB = LOB + LB;
            binary_depth #(
                .W(W), .FRAC(FRAC), .SIGNED(SIGNED), .ROUND(ROUND), .OVERFLOW(OVERFLOW),
                .PW(PW), .PFRAC(PFRAC), .PSIGNED(PSIGNED), .PROUND(PROUND),
                .POVERFLOW(POVERFLOW), .NMAX(NMAX), .NB(NB), .PB(PB), .LEVELS(LEVELS),
                .LB(LB), .RENORM(RENORM)
            ) u_unit (
                .clk(clk), .rst(rst), .in_valid(lane_v[g]), .in_ready(lane_rdy[g]),
                .in_within(s[LVB + 1]), .in_tight(s[LVB]), .in_levels(s[LOB +: LB]),
                .in_leaf_lo(s[HB +: LEVELS]), .in_leaf_hi(s[NBB +: LEVELS]),
                .in_nodes(s[MB +: NB]), .in_mask(s[PBB +: NMAX]),
                .in_parents(s[CB +: NMAX * PB]), .in_coefs(s[CB-1:0]),
                .out_valid(lane_out[g]), .out_ready(1'b1), .out_found(out_found),
                .out_first(out_first), .out_last(out_last));
            assign done_v[g] = fin[g];
            assign done_id[g*48 +: 48] = pid[g];
            wire same = {out_found, out_first, out_last} == (e ^ {{RW-1{1'b0}}, FLIP != 0});
`ifdef VERILATOR
            always @(posedge clk) begin
                if (!rst && lane_out[g])
                    pl_check(3, {32'd0, op[g]}, {31'd0, same});
                if (!rst && lane_v[g] && lane_rdy[g])
                    pl_take(3, g, {32'd0, nxt[g]});
            end
`else
            /* verilator lint_off UNUSEDSIGNAL */
            wire unused = same;
            /* verilator lint_on UNUSEDSIGNAL */
`endif
        end
    endgenerate
endmodule
