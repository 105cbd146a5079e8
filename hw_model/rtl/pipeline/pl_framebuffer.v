`timescale 1ns / 1ps
// The framebuffer writer (docs/hardware.md §Memory): each cycle, once the memory
// channel is free, it writes one shaded pixel from rs_to_fb, or else a burst of at
// most 64 background pixels of the oldest culled tile (culls arrive from the envelope
// tester and are written from the next cycle on), each a request on the channel. It
// acts first in the cycle, so it sees the channel as the last cycle left it.
module pl_framebuffer #(
    parameter integer FILLQ = 1,
    parameter integer NC = 16,
    parameter integer PIXEL_BYTES = 8,
    parameter integer MEM_BW = 2097152
) (
    input  wire             clk,
    input  wire             rst,
    input  wire [63:0]      now,
    input  wire             in_ok,
    // Only the item's id is written.
    /* verilator lint_off UNUSEDSIGNAL */
    input  wire [IW-1:0]    in_item,
    /* verilator lint_on UNUSEDSIGNAL */
    output wire             in_pop,
    input  wire [7:0]       cull_n,
    input  wire [NC*48-1:0] cull_id,
    input  wire [NC*32-1:0] cull_px,
    input  wire [63:0]      mem_in,
    output wire [63:0]      mem_out,
    output reg  [63:0]      pixels_written,
    output reg  [63:0]      background_written
);
`include "pl_defs.vh"
    // The parameters in 64-bit arithmetic.
    localparam [63:0] PIXEL_BYTES_W = 64'(PIXEL_BYTES);
    localparam [63:0] MEM_BW_W = 64'(MEM_BW);
    // The clocked blocks compute with blocking temporaries and commit state with <=
    // (pl_contexts: its stacks are working state of one block, as a software step).
    /* verilator lint_off BLKSEQ */
    localparam integer AW = (FILLQ + NC <= 2) ? 1 : $clog2(FILLQ + NC);
    localparam integer RSZ = 1 << AW;
    reg [47:0] f_id [0:RSZ-1];
    reg [31:0] f_left [0:RSZ-1];
    reg [AW-1:0] f_head;
    reg [AW:0] f_len;

    wire [63:0] channel = (mem_in + MEM_BW_W - 1) / MEM_BW_W;
    wire fill = f_len != 0;
    wire act = (in_ok || fill) && !(channel > now);
    assign in_pop = act && in_ok;
    wire do_fill = act && !in_ok;
    wire [31:0] burst = (f_left[f_head] < 32'd64) ? f_left[f_head] : 32'd64;
    wire [63:0] start = (now * MEM_BW_W > mem_in) ? now * MEM_BW_W : mem_in;
    assign mem_out = in_pop ? start + PIXEL_BYTES_W * 64'd65536
                   : do_fill ? start + {32'd0, burst} * PIXEL_BYTES_W * 64'd65536 : mem_in;

    integer i;
    reg [AW-1:0] h, wp;
    reg [AW:0] l;
    always @(posedge clk) begin
        if (rst) begin
            f_head <= 0;
            f_len <= 0;
            pixels_written <= 0;
            background_written <= 0;
        end else begin
            h = f_head;
            l = f_len;
            if (in_pop) pixels_written <= pixels_written + 1;
            if (do_fill) begin
                background_written <= background_written + {32'd0, burst};
                if (f_left[f_head] == burst) begin
                    h = h + 1'b1;
                    l = l - 1'b1;
                end else begin
                    f_left[f_head] <= f_left[f_head] - burst;
                end
            end
            wp = f_head + f_len[AW-1:0];
            for (i = 0; i < NC; i = i + 1) begin
                if (i < {24'd0, cull_n}) begin
                    f_id[wp] <= cull_id[i*48 +: 48];
                    f_left[wp] <= cull_px[i*32 +: 32];
                    wp = wp + 1'b1;
                    l = l + 1'b1;
                end
            end
            f_head <= h;
            f_len <= l;
        end
    end

`ifdef VERILATOR
    always @(posedge clk) begin
        if (!rst) begin
            if (in_pop) begin
                pl_event(now, 4, 5, {16'd0, in_item[40 +: 48]}, 0, 0);
                pl_event(now, 10, 5, {16'd0, in_item[40 +: 48]}, 0, 1);
            end
            if (do_fill) pl_event(now, 11, 5, {16'd0, f_id[f_head]}, burst, 0);
        end
    end
`endif
endmodule
