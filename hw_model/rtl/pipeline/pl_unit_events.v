`timescale 1ns / 1ps
// The trace of one unit slot's items, for the Verilator harness (harness.cpp,
// docs/correlate.md): in each cycle, for every item it delivers, a push into the
// output link and its retire event, and for the item it takes, the pop from the input
// link and its issue event with the item's operations. The key orders a cycle's events
// as the timing model emits them (RANK: the unit's place, back of the pipeline first).
// Bench code only: without VERILATOR the module is empty, and nothing it computes
// reaches the rest of the top.
module pl_unit_events #(
    parameter integer CAP = 4,
    parameter integer INFL = 4,
    parameter integer PART = 0,
    parameter integer LIN = 0,
    parameter integer LOUT = 1,
    parameter integer RANK = 5
) (
    input wire                clk,
    input wire                rst,
    input wire [63:0]         now,
    input wire [7:0]          out_push_n,
    input wire [CAP*IW-1:0]   items,
    input wire [INFL*32-1:0]  out_push_beats,
    input wire                in_pop,
    input wire [47:0]         in_id,    // the item taken: its id
    input wire [31:0]         n_ops
);
`include "pl_defs.vh"
    integer j;
`ifdef VERILATOR
    always @(posedge clk) begin
        if (!rst) begin
            for (j = 0; j < CAP; j = j + 1)
                if (j < {24'd0, out_push_n}) begin
                    pl_event(now, 3, LOUT, {16'd0, items[j*IW + 40 +: 48]},
                             out_push_beats[j*32 +: 32], (RANK << 24) | (j << 12));
                    pl_event(now, 2, PART, {16'd0, items[j*IW + 40 +: 48]}, 0,
                             (RANK << 24) | (j << 12) | 1);
                end
            if (in_pop) begin
                pl_event(now, 4, LIN, {16'd0, in_id}, 0, (RANK << 24) | (255 << 12));
                pl_event(now, 1, PART, {16'd0, in_id}, n_ops,
                         (RANK << 24) | (255 << 12) | 1);
            end
        end
    end
`endif
endmodule
