`timescale 1ns / 1ps
// The shell of one unit's slot (docs/hardware.md §Timing model): the items in flight,
// oldest result first, each ready a number of cycles after its issue that the unit's
// wrapper computes from the item's work (pipelined units: ceil(ops / lanes) * interval
// - 1 + latency; units of dependent steps: the chain's duration), an issue port that
// frees `occ` cycles after an issue, at most CAP items held, and the discipline: under
// STALL, while a finished item cannot leave the whole unit holds, so nothing issues and
// every unfinished item is as many cycles later. That hold is a clock enable: the
// unit's own time `lt` does not advance in a held cycle, and every ready cycle and the
// issue port's are kept in it (the model's shift of the pending results).
//
// Per cycle: the wrapper sees which items are ready (rdy, in order), delivers a prefix
// of them (n_ret) and says whether the next one was blocked (stall_now); the slot then
// issues the input's head (issue) when it may, and classifies the cycle as busy
// (issuing: an item's operations still issuing, a unit of chains: some context
// working), stalled (blocked, or full) or starved.
//
// EXT = 1 (a unit's reference RTL in the slot): the wrapper, not a formula, says when
// things happen. An issued item is ready when the wrapper names it on ext_done (its
// last result left the unit, up to NL of them a cycle, by item id; from registers, so
// never in the cycle of its issue), and the issue port is busy from the issue to the
// cycle the wrapper raises ext_free (its last operation went into the unit); in_occ and
// in_roff are unused.
module pl_slot #(
    parameter integer CAP = 4,
    parameter integer STALL = 1,
    parameter integer CHAINED = 0,
    parameter integer EXT = 0,
    parameter integer NL = 1
) (
    input  wire              clk,
    input  wire              rst,
    input  wire              count_en,
    // Items in flight: ready flags and items, oldest result first.
    output wire [CAP-1:0]    rdy,
    output wire [CAP*IW-1:0] items,
    // Delivery.
    input  wire [7:0]        n_ret,
    input  wire              stall_now,
    // Issue.
    input  wire              in_ok,
    input  wire [IW-1:0]     in_item,
    input  wire [63:0]       in_occ,
    input  wire [63:0]       in_roff,
    output wire              issue,
    // EXT = 1: the wrapper's timing.
    input  wire              ext_free,
    input  wire [NL-1:0]     ext_done_v,
    input  wire [NL*48-1:0]  ext_done_id,
    // Cycle counters.
    output reg  [63:0]       n_busy,
    output reg  [63:0]       n_stalled,
    output reg  [63:0]       n_starved
);
`include "pl_defs.vh"
    // The clocked blocks compute with blocking temporaries and commit state with <=
    // (pl_contexts: its stacks are working state of one block, as a software step).
    /* verilator lint_off BLKSEQ */
    reg [IW-1:0] e_item [0:CAP-1];
    reg [63:0]   e_ready [0:CAP-1];
    reg [7:0]    len;
    reg [63:0]   lt;
    reg [63:0]   busy_until;

    // Each entry's ready cycle as of this cycle: under EXT, an entry the wrapper names
    // now is ready now.
    wire [63:0] eff [0:CAP-1];
    genvar g, h;
    generate
        for (g = 0; g < CAP; g = g + 1) begin : g_out
            wire [NL-1:0] hit;
            for (h = 0; h < NL; h = h + 1) begin : g_hit
                assign hit[h] = (EXT != 0) && ext_done_v[h]
                                && ext_done_id[h*48 +: 48] == e_item[g][40 +: 48];
            end
            assign eff[g] = (|hit) ? lt : e_ready[g];
            assign rdy[g] = ({24'd0, len} > g) && (eff[g] <= lt);
            assign items[g*IW +: IW] = e_item[g];
        end
    endgenerate

    wire frozen = (STALL != 0) && stall_now;
    wire [7:0] left = len - n_ret;
    wire [31:0] nr = {24'd0, n_ret};
    assign issue = !frozen && (lt >= busy_until) && ({24'd0, left} < CAP) && in_ok;

    integer j;
    reg [7:0] pos, nl;
    reg [63:0] r, bu, last;
    reg busy;
    always @(posedge clk) begin
        if (rst) begin
            len <= 0;
            lt <= 0;
            busy_until <= 0;
            n_busy <= 0;
            n_stalled <= 0;
            n_starved <= 0;
        end else begin
            // Remove the delivered prefix, insert the issued item after every item
            // ready no later than it.
            r = (EXT != 0) ? {64{1'b1}} : lt + in_roff;
            pos = 0;
            for (j = 0; j < CAP; j = j + 1)
                if (j < {24'd0, left} && eff[j + nr] <= r) pos = pos + 1'b1;
            for (j = 0; j < CAP; j = j + 1) begin
                if (issue && j == {24'd0, pos}) begin
                    e_item[j] <= in_item;
                    e_ready[j] <= r;
                end else if (issue && j > {24'd0, pos}) begin
                    if (j - 1 + nr < CAP) begin
                        e_item[j] <= e_item[j - 1 + nr];
                        e_ready[j] <= eff[j - 1 + nr];
                    end
                end else if (j + nr < CAP) begin
                    e_item[j] <= e_item[j + nr];
                    e_ready[j] <= eff[j + nr];
                end
            end
            nl = left + {7'd0, issue};
            if (EXT != 0) bu = ext_free ? lt + 1 : (issue ? {64{1'b1}} : busy_until);
            else bu = issue ? lt + in_occ : busy_until;
            len <= nl;
            busy_until <= bu;
            // The cycle's class, after delivery and issue.
            last = 0;
            if (CHAINED != 0) begin
                for (j = 0; j < CAP; j = j + 1) begin
                    if (issue && j == {24'd0, pos}) begin
                        if (r > last) last = r;
                    end else if (issue && j > {24'd0, pos}) begin
                        if (j - 1 + nr < CAP && j < {24'd0, nl} && eff[j - 1 + nr] > last)
                            last = eff[j - 1 + nr];
                    end else if (j + nr < CAP && j < {24'd0, nl} && eff[j + nr] > last) begin
                        last = eff[j + nr];
                    end
                end
            end else begin
                last = bu;
            end
            busy = !frozen && (lt < last);
            if (count_en) begin
                if (busy) n_busy <= n_busy + 1;
                else if (stall_now || {24'd0, nl} >= CAP) n_stalled <= n_stalled + 1;
                else n_starved <= n_starved + 1;
            end
            if (!frozen) lt <= lt + 1;
        end
    end
endmodule
