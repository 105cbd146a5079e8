`timescale 1ns / 1ps
// A bounded link FIFO counted in beats (docs/hardware.md §Payloads and FIFOs,
// src/timing/fifo.rs): an item of k beats takes k entries of DEPTH; the link moves a
// beat a cycle, so an item pushed at cycle c is at the consumer's head from
// max(tail, c) + k on, where tail is when the item before it finished crossing. The
// consumer pops at most one item a cycle (valid = head_ok, ready = pop); the producer
// acts after the consumer in the same cycle (parts act back to front), sees the room
// the pop left (occ_ap, combinational) and may push up to NP items in one cycle, each
// fitting if its beats fit or the FIFO is empty (an oversized item streams through).
module pl_fifo #(
    parameter integer DEPTH = 4,
    parameter integer NP = 4
) (
    input  wire              clk,
    input  wire              rst,
    input  wire [63:0]       now,
    input  wire              count_en,
    // Consumer.
    output wire              head_ok,
    output wire [IW-1:0]     head_item,
    input  wire              pop,
    // Producer.
    output wire [31:0]       occ_ap,
    input  wire [7:0]        push_n,
    input  wire [NP*IW-1:0]  push_item,
    input  wire [NP*32-1:0]  push_beats,
    // Statistics over the counted cycles: largest and summed end-of-cycle occupancy.
    output reg  [31:0]       occ_max,
    output reg  [63:0]       occ_sum
);
`include "pl_defs.vh"
    // The clocked blocks compute with blocking temporaries and commit state with <=
    // (pl_contexts: its stacks are working state of one block, as a software step).
    /* verilator lint_off BLKSEQ */
    localparam integer AW = (DEPTH <= 1) ? 1 : $clog2(DEPTH);
    localparam integer RSZ = 1 << AW;

    reg [IW-1:0] e_item [0:RSZ-1];
    reg [63:0]   e_ready [0:RSZ-1];
    reg [31:0]   e_beats [0:RSZ-1];
    reg [AW-1:0] head;
    reg [AW:0]   len;
    reg [31:0]   occ;
    reg [63:0]   tail;

    assign head_ok = (len != 0) && (e_ready[head] <= now);
    assign head_item = e_item[head];
    assign occ_ap = occ - ((pop && head_ok) ? e_beats[head] : 32'd0);

    integer i;
    reg [63:0] t;
    reg [31:0] o;
    reg [AW-1:0] wp;
    reg [AW:0] l;
    always @(posedge clk) begin
        if (rst) begin
            head <= 0;
            len <= 0;
            occ <= 0;
            tail <= 0;
            occ_max <= 0;
            occ_sum <= 0;
        end else begin
            t = tail;
            o = occ_ap;
            l = len - {{AW{1'b0}}, (pop && head_ok)};
            wp = head + len[AW-1:0];
            for (i = 0; i < NP; i = i + 1) begin
                if (i < {24'd0, push_n}) begin
                    t = ((t > now) ? t : now) + {32'd0, push_beats[i*32 +: 32]};
                    e_item[wp] <= push_item[i*IW +: IW];
                    e_beats[wp] <= push_beats[i*32 +: 32];
                    e_ready[wp] <= t;
                    wp = wp + 1'b1;
                    o = o + push_beats[i*32 +: 32];
                    l = l + 1'b1;
                end
            end
            if (pop && head_ok) head <= head + 1'b1;
            len <= l;
            occ <= o;
            tail <= t;
            if (count_en) begin
                occ_sum <= occ_sum + {32'd0, o};
                if (o > occ_max) occ_max <= o;
            end
        end
    end
endmodule
