`timescale 1ns / 1ps
// The pipeline top (docs/hardware.md §Timing model): the traversal contexts with their
// stacks and dispatch, the coefficient transformer → perturbation max unit → envelope
// tester loop, the binary-depth unit, the root solver, the framebuffer writer, the
// six bounded links and the memory channel, on one clock. Each unit sits in a slot
// whose content is a parameter (<UNIT>_RTL: 0 a shell that takes the unit's work per
// item from the trace's work images and honours its lanes, interval, latency, items in
// flight and the discipline; 1 the unit's reference RTL, not wired yet).
//
// Within a cycle the parts act from the back to the front, as the timing model's do
// (framebuffer, root solver, binary-depth unit, envelope tester, perturbation max
// unit, coefficient transformer, dispatch): a consumer's pop is combinational into its
// producer's room, and the memory channel's state passes from requester to requester
// in that order. The work images come from `convpipe simulate --trace DIR`
// (`+trace=DIR`), the parameters from DIR/params.f.
module pipeline_top #(
    parameter integer LEVELS = 5,
    parameter integer IMG_W = 32,
    parameter integer IMG_H = 32,
    parameter integer N_TILES = 1,
    parameter integer N_PIXELS = 1,
    parameter integer N_RAYS = 1,
    parameter integer HAS_PMU = 1,
    parameter integer STALL = 1,
    parameter integer CONTEXTS = 8,
    parameter integer STACK_DEPTH = 32,
    parameter integer COEF_BUF = 65536,
    parameter integer CT_LAT = 2, CT_IV = 1, CT_LANES = 4, CT_INFL = 4, CT_RTL = 0,
    parameter integer PMU_LAT = 4, PMU_IV = 1, PMU_LANES = 1, PMU_INFL = 6, PMU_RTL = 0,
    parameter integer ET_LAT = 2, ET_IV = 1, ET_LANES = 2, ET_INFL = 4, ET_RTL = 0,
    parameter integer BDU_LAT = 3, BDU_IV = 1, BDU_LANES = 2, BDU_INFL = 8, BDU_RTL = 0,
    parameter integer RS_LAT = 40, RS_IV = 1, RS_LANES = 8, RS_INFL = 32, RS_RTL = 0,
    parameter integer FLD_LAT_0 = 12, FLD_IV_0 = 1,
    parameter integer FLD_LAT_1 = 24, FLD_IV_1 = 1,
    parameter integer FLD_LAT_2 = 30, FLD_IV_2 = 2,
    parameter integer FLD_LAT_3 = 30, FLD_IV_3 = 3,
    parameter integer FLD_LAT_4 = 12, FLD_IV_4 = 1,
    parameter integer POLY_LAT = 3, POLY_IV = 1,
    parameter integer FU_LAT_0 = 40, FU_IV_0 = 1, FU_LANES_0 = 2,
    parameter integer FU_LAT_1 = 8, FU_IV_1 = 1, FU_LANES_1 = 4,
    parameter integer FU_LAT_2 = 10, FU_IV_2 = 1, FU_LANES_2 = 2,
    parameter integer D_CTX_CT = 4, D_CT_PMU = 4, D_PMU_ET = 4,
    parameter integer D_ET_BDU = 8, D_BDU_RS = 8, D_RS_FB = 4,
    parameter integer BEAT_W = 512,
    parameter integer COEF_BITS = 48,
    parameter integer PERT_BITS = 48,
    parameter integer FIELD_BITS = 64,
    parameter integer PIXEL_BYTES = 8,
    parameter integer MEM_BW = 2097152,
    parameter integer MEM_LAT = 100,
    parameter integer REC_MISS_0 = 0, REC_CNT_0 = 1, REC_WORDS_0 = 5,
    parameter integer REC_MISS_1 = 0, REC_CNT_1 = 1, REC_WORDS_1 = 8,
    parameter integer REC_MISS_2 = 0, REC_CNT_2 = 1, REC_WORDS_2 = 12,
    parameter integer REC_MISS_3 = 0, REC_CNT_3 = 1, REC_WORDS_3 = 14,
    parameter integer REC_MISS_4 = 0, REC_CNT_4 = 1, REC_WORDS_4 = 8,
    parameter integer SCENE_HELD = 0,
    parameter integer SPILL_MAX = 1,
    parameter integer FILLQ = 1,
    // A real unit's formats and work (pl_real_pipe; correlate writes them with its files).
    parameter integer COEF_FRAC = 40, COEF_SIGNED = 1, COEF_ROUND = 0, COEF_OVF = 1,
    parameter integer PERT_FRAC = 24, PERT_SIGNED = 1,
    parameter integer CT_N_OPS = 1, CT_STIM_W = 523, CT_RESP_W = 480, CT_FLIP = 0,
    parameter integer ET_N_OPS = 1, ET_STIM_W = 564, ET_RESP_W = 49, ET_FLIP = 0,
    parameter integer PERT_ROUND = 0, PERT_OVF = 1,
    parameter integer PMU_N_OPS = 1, PMU_NMAX = 4, PMU_NB = 3, PMU_PB = 6, PMU_FLIP = 0,
    parameter integer BDU_N_OPS = 1, BDU_NMAX = 1, BDU_NB = 1, BDU_PB = 6,
    parameter integer BDU_LEVELS = 12, BDU_LB = 8, BDU_RENORM = 0, BDU_FLIP = 0
) (
    input  wire         clk,
    input  wire         rst,
    // The frame is over: every pixel written and the channel idle.
    output wire         finished,
    output reg  [63:0]  cycle,
    // Per unit (CT, PMU, ET, BDU, RS) busy, stalled and starved cycles.
    output wire [5*3*64-1:0] unit_counts,
    // Per link (ctx_to_ct, ct_to_pmu, pmu_to_et, et_to_bdu, bdu_to_rs, rs_to_fb) the
    // largest and summed end-of-cycle occupancy in beats.
    output wire [6*32-1:0]   fifo_max,
    output wire [6*64-1:0]   fifo_sum
);
`include "pl_defs.vh"
    localparam integer CT_N = CT_INFL < 1 ? 1 : CT_INFL;
    localparam integer PMU_N = PMU_INFL < 1 ? 1 : PMU_INFL;
    localparam integer ET_N = ET_INFL < 1 ? 1 : ET_INFL;
    localparam integer BDU_N = BDU_INFL < 1 ? 1 : BDU_INFL;
    localparam integer RS_N = RS_INFL < 1 ? 1 : RS_INFL;

    wire count_en = !finished;
    wire [63:0] mem_free, mem_fb, mem_rs;
    wire [63:0] px_written, bg_written;
    // Stack entries spilled and read back (kept for waveforms).
    /* verilator lint_off UNUSEDSIGNAL */
    wire [63:0] spills, refills;
    /* verilator lint_on UNUSEDSIGNAL */
    // Every pixel of the image is written once, shaded or as background.
    wire done = (px_written + bg_written) == IMG_W * IMG_H;
    localparam [63:0] MEM_BW_W = 64'(MEM_BW);
    assign finished = done && (cycle >= (mem_free + MEM_BW_W - 1) / MEM_BW_W);
    always @(posedge clk) begin
        if (rst) cycle <= 0;
        else cycle <= cycle + 1;
    end

    // Links.
    wire c2c_ok, c2p_ok, p2e_ok, e2b_ok, b2r_ok, r2f_ok;
    wire [IW-1:0] c2c_item, c2p_item, p2e_item, e2b_item, b2r_item, r2f_item;
    wire c2c_pop, c2p_pop, p2e_pop, e2b_pop, b2r_pop, r2f_pop;
    wire [31:0] c2p_occ, e2b_occ, b2r_occ, r2f_occ;
    // pmu_to_et's room: unused without the perturbation max unit.
    /* verilator lint_off UNUSEDSIGNAL */
    wire [31:0] p2e_occ;
    /* verilator lint_on UNUSEDSIGNAL */
    wire [7:0] c2p_n, p2e_n, e2b_n, b2r_n, r2f_n;
    wire [CT_N*IW-1:0] c2p_items;
    wire [CT_N*32-1:0] c2p_beats;
    wire [PMU_N*IW-1:0] p2e_items;
    wire [PMU_N*32-1:0] p2e_beats;
    wire [4*ET_N*IW-1:0] e2b_items;
    wire [4*ET_N*32-1:0] e2b_beats;
    wire [BDU_N*IW-1:0] b2r_items;
    wire [BDU_N*32-1:0] b2r_beats;
    wire [RS_N*IW-1:0] r2f_items;
    wire [RS_N*32-1:0] r2f_beats;

    // The envelope tester's input: pmu_to_et, or ct_to_pmu without the PMU.
    wire et_in_ok = HAS_PMU != 0 ? p2e_ok : c2p_ok;
    wire [IW-1:0] et_in_item = HAS_PMU != 0 ? p2e_item : c2p_item;
    wire et_pop;
    wire pmu_pop;
    assign c2p_pop = HAS_PMU != 0 ? pmu_pop : et_pop;
    assign p2e_pop = HAS_PMU != 0 ? et_pop : 1'b0;

    pl_fifo #(.DEPTH(D_CT_PMU), .NP(CT_N)) u_ct_pmu (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .head_ok(c2p_ok), .head_item(c2p_item), .pop(c2p_pop), .occ_ap(c2p_occ),
        .push_n(c2p_n), .push_item(c2p_items), .push_beats(c2p_beats),
        .occ_max(fifo_max[1*32 +: 32]), .occ_sum(fifo_sum[1*64 +: 64]));
    pl_fifo #(.DEPTH(D_PMU_ET), .NP(PMU_N)) u_pmu_et (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .head_ok(p2e_ok), .head_item(p2e_item), .pop(p2e_pop), .occ_ap(p2e_occ),
        .push_n(HAS_PMU != 0 ? p2e_n : 8'd0), .push_item(p2e_items), .push_beats(p2e_beats),
        .occ_max(fifo_max[2*32 +: 32]), .occ_sum(fifo_sum[2*64 +: 64]));
    pl_fifo #(.DEPTH(D_ET_BDU), .NP(4*ET_N)) u_et_bdu (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .head_ok(e2b_ok), .head_item(e2b_item), .pop(e2b_pop), .occ_ap(e2b_occ),
        .push_n(e2b_n), .push_item(e2b_items), .push_beats(e2b_beats),
        .occ_max(fifo_max[3*32 +: 32]), .occ_sum(fifo_sum[3*64 +: 64]));
    pl_fifo #(.DEPTH(D_BDU_RS), .NP(BDU_N)) u_bdu_rs (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .head_ok(b2r_ok), .head_item(b2r_item), .pop(b2r_pop), .occ_ap(b2r_occ),
        .push_n(b2r_n), .push_item(b2r_items), .push_beats(b2r_beats),
        .occ_max(fifo_max[4*32 +: 32]), .occ_sum(fifo_sum[4*64 +: 64]));
    pl_fifo #(.DEPTH(D_RS_FB), .NP(RS_N)) u_rs_fb (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .head_ok(r2f_ok), .head_item(r2f_item), .pop(r2f_pop), .occ_ap(r2f_occ),
        .push_n(r2f_n), .push_item(r2f_items), .push_beats(r2f_beats),
        .occ_max(fifo_max[5*32 +: 32]), .occ_sum(fifo_sum[5*64 +: 64]));

    // The framebuffer.
    wire [7:0] cull_n;
    wire [4*ET_N*48-1:0] cull_id;
    wire [4*ET_N*32-1:0] cull_px;
    pl_framebuffer #(.FILLQ(FILLQ), .NC(4*ET_N), .PIXEL_BYTES(PIXEL_BYTES), .MEM_BW(MEM_BW)) u_fb (
        .clk(clk), .rst(rst), .now(cycle), .in_ok(r2f_ok), .in_item(r2f_item), .in_pop(r2f_pop),
        .cull_n(cull_n), .cull_id(cull_id), .cull_px(cull_px),
        .mem_in(mem_free), .mem_out(mem_fb),
        .pixels_written(px_written), .background_written(bg_written));

    // The root solver.
    pl_unit_rs #(
        .RTL(RS_RTL), .LAT(RS_LAT), .IV(RS_IV), .LANES(RS_LANES), .INFL(RS_N), .STALL(STALL),
        .D_OUT(D_RS_FB), .BEAT_W(BEAT_W), .FIELD_BITS(FIELD_BITS), .PIXEL_BYTES(PIXEL_BYTES),
        .N_PIXELS(N_PIXELS), .N_RAYS(N_RAYS),
        .FLD_LAT_0(FLD_LAT_0), .FLD_IV_0(FLD_IV_0), .FLD_LAT_1(FLD_LAT_1), .FLD_IV_1(FLD_IV_1),
        .FLD_LAT_2(FLD_LAT_2), .FLD_IV_2(FLD_IV_2), .FLD_LAT_3(FLD_LAT_3), .FLD_IV_3(FLD_IV_3),
        .FLD_LAT_4(FLD_LAT_4), .FLD_IV_4(FLD_IV_4), .POLY_LAT(POLY_LAT), .POLY_IV(POLY_IV),
        .FU_LAT_0(FU_LAT_0), .FU_IV_0(FU_IV_0), .FU_LANES_0(FU_LANES_0),
        .FU_LAT_1(FU_LAT_1), .FU_IV_1(FU_IV_1), .FU_LANES_1(FU_LANES_1),
        .FU_LAT_2(FU_LAT_2), .FU_IV_2(FU_IV_2), .FU_LANES_2(FU_LANES_2),
        .MEM_BW(MEM_BW), .MEM_LAT(MEM_LAT),
        .REC_MISS_0(REC_MISS_0), .REC_CNT_0(REC_CNT_0), .REC_WORDS_0(REC_WORDS_0),
        .REC_MISS_1(REC_MISS_1), .REC_CNT_1(REC_CNT_1), .REC_WORDS_1(REC_WORDS_1),
        .REC_MISS_2(REC_MISS_2), .REC_CNT_2(REC_CNT_2), .REC_WORDS_2(REC_WORDS_2),
        .REC_MISS_3(REC_MISS_3), .REC_CNT_3(REC_CNT_3), .REC_WORDS_3(REC_WORDS_3),
        .REC_MISS_4(REC_MISS_4), .REC_CNT_4(REC_CNT_4), .REC_WORDS_4(REC_WORDS_4)
    ) u_rs (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .in_ok(b2r_ok), .in_item(b2r_item), .in_pop(b2r_pop),
        .out_occ_ap(r2f_occ), .out_push_n(r2f_n), .out_push_item(r2f_items),
        .out_push_beats(r2f_beats), .mem_in(mem_fb), .mem_out(mem_rs),
        .n_busy(unit_counts[12*64 +: 64]), .n_stalled(unit_counts[13*64 +: 64]),
        .n_starved(unit_counts[14*64 +: 64]));

    // The binary-depth unit.
    pl_unit_bdu #(
        .RTL(BDU_RTL), .LAT(BDU_LAT), .IV(BDU_IV), .LANES(BDU_LANES), .INFL(BDU_N),
        .STALL(STALL), .D_OUT(D_BDU_RS), .BEAT_W(BEAT_W), .FIELD_BITS(FIELD_BITS),
        .N_PIXELS(N_PIXELS),
        .COEF_BITS(COEF_BITS), .COEF_FRAC(COEF_FRAC), .COEF_SIGNED(COEF_SIGNED),
        .COEF_ROUND(COEF_ROUND), .COEF_OVF(COEF_OVF), .PERT_BITS(PERT_BITS),
        .PERT_FRAC(PERT_FRAC), .PERT_SIGNED(PERT_SIGNED), .PERT_ROUND(PERT_ROUND),
        .PERT_OVF(PERT_OVF), .NMAX(BDU_NMAX), .NB(BDU_NB), .PB(BDU_PB),
        .DEPTH_LEVELS(BDU_LEVELS), .LB(BDU_LB), .RENORM(BDU_RENORM), .N_OPS(BDU_N_OPS),
        .FLIP(BDU_FLIP)
    ) u_bdu (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .in_ok(e2b_ok), .in_item(e2b_item), .in_pop(e2b_pop),
        .out_occ_ap(b2r_occ), .out_push_n(b2r_n), .out_push_item(b2r_items),
        .out_push_beats(b2r_beats),
        .n_busy(unit_counts[9*64 +: 64]), .n_stalled(unit_counts[10*64 +: 64]),
        .n_starved(unit_counts[11*64 +: 64]));

    // The envelope tester.
    wire [7:0] tp_n, rel_n;
    wire [4*ET_N*IW-1:0] tp_item;
    wire [4*ET_N*8-1:0] tp_j;
    wire [ET_N*8-1:0] rel_ctx;
    pl_unit_et #(
        .RTL(ET_RTL), .LAT(ET_LAT), .IV(ET_IV), .LANES(ET_LANES), .INFL(ET_N), .STALL(STALL),
        .D_OUT(D_ET_BDU), .BEAT_W(BEAT_W), .COEF_BITS(COEF_BITS), .LEVELS(LEVELS),
        .N_TILES(N_TILES), .N_PIXELS(N_PIXELS), .LIN(HAS_PMU != 0 ? 2 : 1),
        .PERT_BITS(PERT_BITS), .COEF_FRAC(COEF_FRAC), .COEF_SIGNED(COEF_SIGNED),
        .COEF_ROUND(COEF_ROUND), .COEF_OVF(COEF_OVF), .PERT_FRAC(PERT_FRAC),
        .PERT_SIGNED(PERT_SIGNED), .N_OPS(ET_N_OPS), .STIM_W(ET_STIM_W),
        .RESP_W(ET_RESP_W), .FLIP(ET_FLIP)
    ) u_et (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .in_ok(et_in_ok), .in_item(et_in_item), .in_pop(et_pop),
        .out_occ_ap(e2b_occ), .out_push_n(e2b_n), .out_push_item(e2b_items),
        .out_push_beats(e2b_beats),
        .tp_n(tp_n), .tp_item(tp_item), .tp_j(tp_j), .rel_n(rel_n), .rel_ctx(rel_ctx),
        .cull_n(cull_n), .cull_id(cull_id), .cull_px(cull_px),
        .n_busy(unit_counts[6*64 +: 64]), .n_stalled(unit_counts[7*64 +: 64]),
        .n_starved(unit_counts[8*64 +: 64]));

    // The perturbation max unit (absent when no shell has perturbations).
    generate
        if (HAS_PMU != 0) begin : g_pmu
            pl_unit_pipe #(
                .KIND(1), .RTL(PMU_RTL), .LAT(PMU_LAT), .IV(PMU_IV), .LANES(PMU_LANES),
                .INFL(PMU_N), .STALL(STALL), .D_OUT(D_PMU_ET), .BEAT_W(BEAT_W),
                .COEF_BITS(COEF_BITS), .PERT_BITS(PERT_BITS), .N_TILES(N_TILES),
                .PART(1), .LIN(1), .LOUT(2), .RANK(4),
                .COEF_FRAC(COEF_FRAC), .COEF_SIGNED(COEF_SIGNED), .COEF_ROUND(COEF_ROUND),
                .COEF_OVF(COEF_OVF), .PERT_FRAC(PERT_FRAC), .PERT_SIGNED(PERT_SIGNED),
                .PERT_ROUND(PERT_ROUND), .PERT_OVF(PERT_OVF), .N_OPS(PMU_N_OPS),
                .NMAX(PMU_NMAX), .NB(PMU_NB), .PB(PMU_PB), .FLIP(PMU_FLIP)
            ) u_pmu (
                .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
                .in_ok(c2p_ok), .in_item(c2p_item), .in_pop(pmu_pop),
                .out_occ_ap(p2e_occ), .out_push_n(p2e_n), .out_push_item(p2e_items),
                .out_push_beats(p2e_beats),
                .n_busy(unit_counts[3*64 +: 64]), .n_stalled(unit_counts[4*64 +: 64]),
                .n_starved(unit_counts[5*64 +: 64]));
        end else begin : g_no_pmu
            assign pmu_pop = 1'b0;
            assign p2e_n = 8'd0;
            assign p2e_items = {PMU_N*IW{1'b0}};
            assign p2e_beats = {PMU_N*32{1'b0}};
            assign unit_counts[3*64 +: 3*64] = {3*64{1'b0}};
        end
    endgenerate

    // The coefficient transformer.
    pl_unit_pipe #(
        .KIND(0), .RTL(CT_RTL), .LAT(CT_LAT), .IV(CT_IV), .LANES(CT_LANES), .INFL(CT_N),
        .STALL(STALL), .D_OUT(HAS_PMU != 0 ? D_CT_PMU : D_CT_PMU), .BEAT_W(BEAT_W),
        .COEF_BITS(COEF_BITS), .PERT_BITS(PERT_BITS), .N_TILES(N_TILES),
        .PART(0), .LIN(0), .LOUT(1), .RANK(5),
        .COEF_FRAC(COEF_FRAC), .COEF_SIGNED(COEF_SIGNED), .COEF_ROUND(COEF_ROUND),
        .COEF_OVF(COEF_OVF), .N_OPS(CT_N_OPS), .STIM_W(CT_STIM_W), .RESP_W(CT_RESP_W),
        .FLIP(CT_FLIP)
    ) u_ct (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .in_ok(c2c_ok), .in_item(c2c_item), .in_pop(c2c_pop),
        .out_occ_ap(c2p_occ), .out_push_n(c2p_n), .out_push_item(c2p_items),
        .out_push_beats(c2p_beats),
        .n_busy(unit_counts[0*64 +: 64]), .n_stalled(unit_counts[1*64 +: 64]),
        .n_starved(unit_counts[2*64 +: 64]));

    // The contexts, dispatch, ctx_to_ct and the memory channel.
    pl_contexts #(
        .CONTEXTS(CONTEXTS), .STACK_DEPTH(STACK_DEPTH), .COEF_BUF(COEF_BUF),
        .SPILL_MAX(SPILL_MAX), .NT(4*ET_N), .D_LINK(D_CTX_CT), .BEAT_W(BEAT_W),
        .COEF_BITS(COEF_BITS), .N_TILES(N_TILES), .MEM_BW(MEM_BW), .MEM_LAT(MEM_LAT),
        .SCENE_HELD(SCENE_HELD), .NR(ET_N)
    ) u_ctx (
        .clk(clk), .rst(rst), .now(cycle), .count_en(count_en),
        .tp_n(tp_n), .tp_item(tp_item), .tp_j(tp_j), .rel_n(rel_n), .rel_ctx(rel_ctx),
        .head_ok(c2c_ok), .head_item(c2c_item), .pop(c2c_pop),
        .occ_max(fifo_max[0*32 +: 32]), .occ_sum(fifo_sum[0*64 +: 64]),
        .mem_in(mem_rs), .mem_free(mem_free), .spills(spills), .refills(refills));
endmodule
