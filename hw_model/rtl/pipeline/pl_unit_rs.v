`timescale 1ns / 1ps
// The root solver's slot with a shell in it (docs/hardware.md §Dependent steps,
// §Function units, §Memory): each ray (rays.hex) holds one of INFL contexts for its
// chain of steps at the context's issue slots (charge::ray_duration: the setup, each
// round of field evaluations waiting for the last one's latency and its function
// units', each piece's bookkeeping, each conversion and halving); it books its calls
// of the shared reciprocal, square-root and atan2 units as one burst from its issue or
// when the unit frees (rays granted in issue order, the oldest first), and reads the
// primitive records the primitive buffer does not hold over the memory channel. Its
// result is ready when the last of these is back; results leave oldest first into
// rs_to_fb. The unit takes an item a cycle.
module pl_unit_rs #(
    parameter integer RTL = 0,
    parameter integer LAT = 40,
    parameter integer IV = 1,
    parameter integer LANES = 8,
    parameter integer INFL = 32,
    parameter integer STALL = 1,
    parameter integer D_OUT = 4,
    parameter integer BEAT_W = 512,
    parameter integer FIELD_BITS = 64,
    parameter integer PIXEL_BYTES = 8,
    parameter integer N_PIXELS = 1,
    parameter integer N_RAYS = 1,
    parameter integer FLD_LAT_0 = 12, FLD_IV_0 = 1,
    parameter integer FLD_LAT_1 = 24, FLD_IV_1 = 1,
    parameter integer FLD_LAT_2 = 30, FLD_IV_2 = 2,
    parameter integer FLD_LAT_3 = 30, FLD_IV_3 = 3,
    parameter integer FLD_LAT_4 = 12, FLD_IV_4 = 1,
    parameter integer POLY_LAT = 3, POLY_IV = 1,
    parameter integer FU_LAT_0 = 40, FU_IV_0 = 1, FU_LANES_0 = 2,
    parameter integer FU_LAT_1 = 8, FU_IV_1 = 1, FU_LANES_1 = 4,
    parameter integer FU_LAT_2 = 10, FU_IV_2 = 1, FU_LANES_2 = 2,
    parameter integer MEM_BW = 2097152,
    parameter integer MEM_LAT = 100,
    parameter integer REC_MISS_0 = 0, REC_CNT_0 = 1, REC_WORDS_0 = 5,
    parameter integer REC_MISS_1 = 0, REC_CNT_1 = 1, REC_WORDS_1 = 8,
    parameter integer REC_MISS_2 = 0, REC_CNT_2 = 1, REC_WORDS_2 = 12,
    parameter integer REC_MISS_3 = 0, REC_CNT_3 = 1, REC_WORDS_3 = 14,
    parameter integer REC_MISS_4 = 0, REC_CNT_4 = 1, REC_WORDS_4 = 8,
    parameter integer RANK = 1
) (
    input  wire                clk,
    input  wire                rst,
    input  wire [63:0]         now,
    input  wire                count_en,
    input  wire                in_ok,
    input  wire [IW-1:0]       in_item,
    output wire                in_pop,
    input  wire [31:0]         out_occ_ap,
    output reg  [7:0]          out_push_n,
    output wire [INFL*IW-1:0]  out_push_item,
    output reg  [INFL*32-1:0]  out_push_beats,
    // The memory channel: when it frees (ticks) before and after this unit's request.
    input  wire [63:0]         mem_in,
    output wire [63:0]         mem_out,
    output wire [63:0]         n_busy,
    output wire [63:0]         n_stalled,
    output wire [63:0]         n_starved
);
`include "pl_defs.vh"
    // The parameters in 64-bit arithmetic.
    localparam [63:0] LAT_W = 64'(LAT);
    localparam [63:0] FIELD_BITS_W = 64'(FIELD_BITS);
    localparam [63:0] PIXEL_BYTES_W = 64'(PIXEL_BYTES);
    localparam [63:0] FLD_LAT_0_W = 64'(FLD_LAT_0);
    localparam [63:0] FLD_IV_0_W = 64'(FLD_IV_0);
    localparam [63:0] FLD_LAT_1_W = 64'(FLD_LAT_1);
    localparam [63:0] FLD_IV_1_W = 64'(FLD_IV_1);
    localparam [63:0] FLD_LAT_2_W = 64'(FLD_LAT_2);
    localparam [63:0] FLD_IV_2_W = 64'(FLD_IV_2);
    localparam [63:0] FLD_LAT_3_W = 64'(FLD_LAT_3);
    localparam [63:0] FLD_IV_3_W = 64'(FLD_IV_3);
    localparam [63:0] FLD_LAT_4_W = 64'(FLD_LAT_4);
    localparam [63:0] FLD_IV_4_W = 64'(FLD_IV_4);
    localparam [63:0] POLY_LAT_W = 64'(POLY_LAT);
    localparam [63:0] POLY_IV_W = 64'(POLY_IV);
    localparam [63:0] FU_LAT_0_W = 64'(FU_LAT_0);
    localparam [63:0] FU_IV_0_W = 64'(FU_IV_0);
    localparam [63:0] FU_LANES_0_W = 64'(FU_LANES_0);
    localparam [63:0] FU_LAT_1_W = 64'(FU_LAT_1);
    localparam [63:0] FU_IV_1_W = 64'(FU_IV_1);
    localparam [63:0] FU_LANES_1_W = 64'(FU_LANES_1);
    localparam [63:0] FU_LAT_2_W = 64'(FU_LAT_2);
    localparam [63:0] FU_IV_2_W = 64'(FU_IV_2);
    localparam [63:0] FU_LANES_2_W = 64'(FU_LANES_2);
    localparam [63:0] MEM_BW_W = 64'(MEM_BW);
    localparam [63:0] MEM_LAT_W = 64'(MEM_LAT);
    localparam [63:0] REC_MISS_0_W = 64'(REC_MISS_0);
    localparam [63:0] REC_CNT_0_W = 64'(REC_CNT_0);
    localparam [63:0] REC_WORDS_0_W = 64'(REC_WORDS_0);
    localparam [63:0] REC_MISS_1_W = 64'(REC_MISS_1);
    localparam [63:0] REC_CNT_1_W = 64'(REC_CNT_1);
    localparam [63:0] REC_WORDS_1_W = 64'(REC_WORDS_1);
    localparam [63:0] REC_MISS_2_W = 64'(REC_MISS_2);
    localparam [63:0] REC_CNT_2_W = 64'(REC_CNT_2);
    localparam [63:0] REC_WORDS_2_W = 64'(REC_WORDS_2);
    localparam [63:0] REC_MISS_3_W = 64'(REC_MISS_3);
    localparam [63:0] REC_CNT_3_W = 64'(REC_CNT_3);
    localparam [63:0] REC_WORDS_3_W = 64'(REC_WORDS_3);
    localparam [63:0] REC_MISS_4_W = 64'(REC_MISS_4);
    localparam [63:0] REC_CNT_4_W = 64'(REC_CNT_4);
    localparam [63:0] REC_WORDS_4_W = 64'(REC_WORDS_4);
    localparam integer CAP = INFL < 1 ? 1 : INFL;
    localparam integer LN = LANES < 1 ? 1 : (LANES > CAP ? CAP : LANES);
    localparam integer IVL = IV < 1 ? 1 : IV;
    localparam integer SLOT = ((CAP + LN - 1) / LN) * IVL;
    localparam integer PART = 4, LIN = 4, LOUT = 5;
    localparam [63:0] SLOT64 = 64'(SLOT);

    generate
        if (RTL != 0) begin : g_rtl
            initial $display("pl_unit_rs: the real unit's RTL is not wired yet");
        end
    endgenerate

    function automatic [63:0] wait_for(input [63:0] l);
        reg [63:0] l1;
        begin
            l1 = (l == 0) ? 64'd1 : l;
            wait_for = ((l1 + SLOT64 - 1) / SLOT64) * SLOT64;
        end
    endfunction

    wire [CAP-1:0] rdy;
    wire [CAP*IW-1:0] items;
    // The root solver reads a pixel's ray only.
    /* verilator lint_off UNUSEDSIGNAL */
    wire [175:0] pw;
    /* verilator lint_on UNUSEDSIGNAL */
    pl_rom #(.W(176), .N(N_PIXELS), .NAME("pixels.hex"), .NR(1)) u_pixels (
        .addr(in_item[8 +: 32]), .data(pw));
    wire [31:0] ray = pw[31:0];
    wire [543:0] rw;
    pl_rom #(.W(544), .N(N_RAYS), .NAME("rays.hex"), .NR(1)) u_rays (
        .addr(ray - 32'd1), .data(rw));
    assign out_push_item = items;

    // Shared function units (atan2, recip, sqrt): lane-cycles when each frees; the
    // records' remainders carried from ray to ray (sim.rs record_bytes).
    reg [63:0] fu_free [0:2];
    reg [63:0] carry [0:4];

    localparam [31:0] BEATS = pl_beats(64 + 8 * PIXEL_BYTES_W, BEAT_W);
    integer j;
    reg [31:0] occ;
    reg blocked;
    always @* begin
        occ = out_occ_ap;
        out_push_n = 0;
        out_push_beats = 0;
        blocked = 0;
        for (j = 0; j < CAP; j = j + 1) begin
            if (!blocked && {24'd0, out_push_n} == j && rdy[j]) begin
                if (occ + BEATS <= D_OUT || occ == 0) begin
                    out_push_beats[j*32 +: 32] = BEATS;
                    occ = occ + BEATS;
                    out_push_n = out_push_n + 1'b1;
                end else begin
                    blocked = 1;
                end
            end
        end
    end

    function automatic [31:0] fld(input [543:0] w, input integer i);
        fld = w[543 - 32*i -: 32];
    endfunction

    // The issued ray's hold, function-unit bookings and record read.
    integer k, f;
    reg [63:0] d, e_tot, fsum, phi, e, q, iv, st, lat, piv, ready, done, start, ln, num, bytes;
    reg [63:0] fu_new [0:2];
    reg [63:0] carry_new [0:4];
    reg [63:0] mem_o;
    always @* begin
        for (f = 0; f < 3; f = f + 1) fu_new[f] = fu_free[f];
        for (k = 0; k < 5; k = k + 1) carry_new[k] = carry[k];
        mem_o = mem_in;
        d = SLOT64;
        ready = now + SLOT64;
        if (ray != 0) begin
            e_tot = 0;
            for (k = 0; k < 5; k = k + 1) e_tot = e_tot + {32'd0, fld(rw, k)};
            fsum = {32'd0, fld(rw, 14)} * FU_LAT_0_W + {32'd0, fld(rw, 15)} * FU_LAT_1_W
                 + {32'd0, fld(rw, 16)} * FU_LAT_2_W;
            phi = (e_tot == 0) ? 64'd0 : (fsum + e_tot - 1) / e_tot;
            d = wait_for(LAT_W);
            for (k = 0; k < 5; k = k + 1) begin
                e = {32'd0, fld(rw, k)};
                q = {32'd0, fld(rw, 5 + k)};
                if (q > e) q = e;
                case (k)
                    0: begin st = FLD_IV_0_W; lat = FLD_LAT_0_W; end
                    1: begin st = FLD_IV_1_W; lat = FLD_LAT_1_W; end
                    2: begin st = FLD_IV_2_W; lat = FLD_LAT_2_W; end
                    3: begin st = FLD_IV_3_W; lat = FLD_LAT_3_W; end
                    default: begin st = FLD_IV_4_W; lat = FLD_LAT_4_W; end
                endcase
                iv = (st == 0) ? 64'd1 : st;
                d = d + (e - q) * iv * SLOT + q * ((iv - 1) * SLOT + wait_for(lat + phi));
            end
            piv = (POLY_IV_W == 0) ? 64'd1 : POLY_IV_W;
            d = d + {32'd0, fld(rw, 10)} * piv * SLOT
                  + ({32'd0, fld(rw, 11)} + {32'd0, fld(rw, 12)})
                    * ((piv - 1) * SLOT + wait_for(POLY_LAT_W));
            ready = now + d;
            for (f = 0; f < 3; f = f + 1) begin
                if (fld(rw, 14 + f) != 0) begin
                    case (f)
                        0: begin ln = FU_LANES_0_W; st = FU_IV_0_W; lat = FU_LAT_0_W; end
                        1: begin ln = FU_LANES_1_W; st = FU_IV_1_W; lat = FU_LAT_1_W; end
                        default: begin ln = FU_LANES_2_W; st = FU_IV_2_W; lat = FU_LAT_2_W; end
                    endcase
                    if (ln == 0) ln = 1;
                    if (st == 0) st = 1;
                    start = (now * ln > fu_free[f]) ? now * ln : fu_free[f];
                    fu_new[f] = start + {32'd0, fld(rw, 14 + f)} * st;
                    done = (fu_new[f] + ln - 1) / ln + lat;
                    if (done > ready) ready = done;
                end
            end
            bytes = 0;
            for (k = 0; k < 5; k = k + 1) begin
                e = {32'd0, fld(rw, k)};
                case (k)
                    0: begin q = REC_MISS_0_W; ln = REC_CNT_0_W; st = REC_WORDS_0_W; end
                    1: begin q = REC_MISS_1_W; ln = REC_CNT_1_W; st = REC_WORDS_1_W; end
                    2: begin q = REC_MISS_2_W; ln = REC_CNT_2_W; st = REC_WORDS_2_W; end
                    3: begin q = REC_MISS_3_W; ln = REC_CNT_3_W; st = REC_WORDS_3_W; end
                    default: begin q = REC_MISS_4_W; ln = REC_CNT_4_W; st = REC_WORDS_4_W; end
                endcase
                if (q != 0 && e != 0) begin
                    num = carry[k] + e * pl_bytes(st * FIELD_BITS_W) * q;
                    bytes = bytes + num / ln;
                    carry_new[k] = num % ln;
                end
            end
            if (bytes != 0) begin
                start = (now * MEM_BW_W > mem_in) ? now * MEM_BW_W : mem_in;
                mem_o = start + bytes * 64'd65536;
                done = (mem_o + MEM_BW_W - 1) / MEM_BW_W + MEM_LAT_W;
                if (done > ready) ready = done;
            end
        end
    end
    assign mem_out = in_pop ? mem_o : mem_in;

    wire [31:0] n_ops = (ray == 0) ? 32'd0
        : fld(rw, 0) + fld(rw, 1) + fld(rw, 2) + fld(rw, 3) + fld(rw, 4);

    pl_slot #(.CAP(CAP), .STALL(STALL), .CHAINED(1)) u_slot (
        .clk(clk), .rst(rst), .count_en(count_en),
        .rdy(rdy), .items(items), .n_ret(out_push_n), .stall_now(blocked),
        .in_ok(in_ok), .in_item(in_item), .in_occ(64'd1), .in_roff(ready - now),
        .issue(in_pop), .ext_free(1'b0), .ext_done_v(1'b0), .ext_done_id(48'd0),
        .n_busy(n_busy), .n_stalled(n_stalled), .n_starved(n_starved));

    always @(posedge clk) begin
        if (rst) begin
            for (f = 0; f < 3; f = f + 1) fu_free[f] <= 0;
            for (k = 0; k < 5; k = k + 1) carry[k] <= 0;
        end else if (in_pop) begin
            for (f = 0; f < 3; f = f + 1) fu_free[f] <= fu_new[f];
            for (k = 0; k < 5; k = k + 1) carry[k] <= carry_new[k];
        end
    end

    pl_unit_events #(.CAP(CAP), .INFL(INFL), .PART(PART), .LIN(LIN), .LOUT(LOUT),
                     .RANK(RANK)) u_events (
        .clk(clk), .rst(rst), .now(now), .out_push_n(out_push_n), .items(items),
        .out_push_beats(out_push_beats), .in_pop(in_pop), .in_id(in_item[40 +: 48]),
        .n_ops(n_ops));
endmodule
