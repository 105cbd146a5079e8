`timescale 1ns / 1ps
// The envelope tester's slot with a shell in it (docs/hardware.md §Timing model,
// §Contexts, stacks and stealing): a pipelined unit like pl_unit_pipe (et_ops of
// tiles.hex) whose finished tile delivers its children (tree.hex): at the quadtree's
// last level the surviving pixels into et_to_bdu one by one while it has room (a tile
// blocked half way resumes at the next pixel), above it the surviving tiles onto the
// tile's context's stack (pl_contexts, bottom-right first so the top-left comes off
// first); then the culled children go to the framebuffer as background and the
// context is free.
//
// RTL = 1 puts the envelope tester's reference RTL in the slot (pl_real_pipe): the
// tile's tests go through the real unit, which decides when it is done.
module pl_unit_et #(
    parameter integer RTL = 0,
    parameter integer LAT = 2,
    parameter integer IV = 1,
    parameter integer LANES = 2,
    parameter integer INFL = 4,
    parameter integer STALL = 1,
    parameter integer D_OUT = 8,
    parameter integer BEAT_W = 512,
    parameter integer COEF_BITS = 48,
    parameter integer LEVELS = 5,
    parameter integer N_TILES = 1,
    parameter integer N_PIXELS = 1,
    parameter integer LIN = 1,
    parameter integer RANK = 3,
    // RTL = 1: the envelope tester's reference RTL in the slot (pl_real_pipe), its
    // formats and the frame's operations (FLIP inverts one expected bit).
    parameter integer PERT_BITS = 48,
    parameter integer COEF_FRAC = 40,
    parameter integer COEF_SIGNED = 1,
    parameter integer COEF_ROUND = 0,
    parameter integer COEF_OVF = 1,
    parameter integer PERT_FRAC = 24,
    parameter integer PERT_SIGNED = 1,
    parameter integer N_OPS = 1,
    parameter integer STIM_W = 564,
    parameter integer RESP_W = 49,
    parameter integer FLIP = 0
) (
    input  wire                  clk,
    input  wire                  rst,
    input  wire [63:0]           now,
    input  wire                  count_en,
    input  wire                  in_ok,
    input  wire [IW-1:0]         in_item,
    output wire                  in_pop,
    // Pixels into et_to_bdu.
    input  wire [31:0]           out_occ_ap,
    output reg  [7:0]            out_push_n,
    output reg  [4*INFL*IW-1:0]  out_push_item,
    output reg  [4*INFL*32-1:0]  out_push_beats,
    // Tiles onto their context's stack, in order, each with the finished item it
    // came from (for the event order).
    output reg  [7:0]            tp_n,
    output reg  [4*INFL*IW-1:0]  tp_item,
    output reg  [4*INFL*8-1:0]   tp_j,
    // Contexts freed.
    output reg  [7:0]            rel_n,
    output reg  [INFL*8-1:0]     rel_ctx,
    // Culled children: id and pixels inside the image.
    output reg  [7:0]            cull_n,
    output reg  [4*INFL*48-1:0]  cull_id,
    output reg  [4*INFL*32-1:0]  cull_px,
    output wire [63:0]           n_busy,
    output wire [63:0]           n_stalled,
    output wire [63:0]           n_starved
);
`include "pl_defs.vh"
    // The clocked blocks compute with blocking temporaries and commit state with <=
    // (pl_contexts: its stacks are working state of one block, as a software step).
    /* verilator lint_off BLKSEQ */
    localparam integer CAP = INFL < 1 ? 1 : INFL;
    localparam integer LN = LANES < 1 ? 1 : LANES;
    localparam integer IVL = IV < 1 ? 1 : IV;
    localparam [63:0] LAT_W = 64'(LAT);
    localparam [31:0] LN32 = LN, IVL32 = IVL;
    localparam integer PART = 2;
    localparam integer LOUT = 3;


    wire [CAP-1:0] rdy;
    wire [CAP*IW-1:0] items;
    reg [1:0] head_next;

    // Work images: each item's tile and children, each child pixel's record.
    wire [(CAP+1)*32-1:0] t_addr;
    wire [(CAP+1)*192-1:0] t_rd;
    wire [CAP*256-1:0] c_rd;
    wire [4*CAP*32-1:0] p_addr;
    wire [4*CAP*176-1:0] p_rd;
    genvar g, h;
    generate
        for (g = 0; g < CAP; g = g + 1) begin : g_a
            assign t_addr[g*32 +: 32] = items[g*IW + 8 +: 32];
            for (h = 0; h < 4; h = h + 1) begin : g_c
                assign p_addr[(4*g+h)*32 +: 32] = c_rd[g*256 + 224 - 64*h +: 32];
            end
        end
    endgenerate
    assign t_addr[CAP*32 +: 32] = in_item[8 +: 32];
    pl_rom #(.W(192), .N(N_TILES), .NAME("tiles.hex"), .NR(CAP+1)) u_tiles (
        .addr(t_addr), .data(t_rd));
    pl_rom #(.W(256), .N(N_TILES), .NAME("tree.hex"), .NR(CAP)) u_tree (
        .addr(t_addr[CAP*32-1:0]), .data(c_rd));
    pl_rom #(.W(176), .N(N_PIXELS), .NAME("pixels.hex"), .NR(4*CAP)) u_pixels (
        .addr(p_addr), .data(p_rd));

    integer j, k, kk;
    reg [31:0] occ, b;
    reg blocked;
    reg [1:0] new_next;
    reg [7:0] n_ret;
    reg [191:0] tw;
    reg [255:0] tr;
    // Records read whole, fields used in part.
    /* verilator lint_off UNUSEDSIGNAL */
    reg [175:0] pw;
    reg [7:0] lvl, ctx;
    reg [19:0] x, y;
    /* verilator lint_on UNUSEDSIGNAL */
    reg [31:0] child;
    reg [4*CAP*8-1:0] px_j, cl_j;
    always @* begin
        occ = out_occ_ap;
        b = 0;
        tw = 0;
        tr = 0;
        pw = 0;
        lvl = 0;
        ctx = 0;
        x = 0;
        y = 0;
        child = 0;
        out_push_n = 0;
        out_push_item = 0;
        out_push_beats = 0;
        tp_n = 0;
        tp_item = 0;
        tp_j = 0;
        rel_n = 0;
        rel_ctx = 0;
        cull_n = 0;
        cull_id = 0;
        cull_px = 0;
        px_j = 0;
        cl_j = 0;
        blocked = 0;
        new_next = 0;
        n_ret = 0;
        for (j = 0; j < CAP; j = j + 1) begin
            if (!blocked && {24'd0, n_ret} == j && rdy[j]) begin
                tw = t_rd[j*192 +: 192];
                tr = c_rd[j*256 +: 256];
                lvl = items[j*IW + 80 +: 8];
                ctx = items[j*IW +: 8];
                x = items[j*IW + 40 +: 20];
                y = items[j*IW + 60 +: 20];
                if ({24'd0, lvl} + 1 == LEVELS) begin
                    for (k = 0; k < 4; k = k + 1) begin
                        if (!blocked && (j != 0 || k >= {30'd0, head_next}) && tw[8 + k]) begin
                            pw = p_rd[(4*j+k)*176 +: 176];
                            b = pl_beats(64'd64 + {32'd0, pw[63:32]} * 64'd10 * COEF_BITS, BEAT_W);
                            if (occ + b <= D_OUT || occ == 0) begin
                                out_push_item[out_push_n*IW +: IW] =
                                    {pw[175:128], tr[224 - 64*k +: 32], 8'd0};
                                out_push_beats[out_push_n*32 +: 32] = b;
                                px_j[out_push_n*8 +: 8] = j[7:0];
                                out_push_n = out_push_n + 1'b1;
                                occ = occ + b;
                            end else begin
                                blocked = 1;
                                new_next = k[1:0];
                            end
                        end
                    end
                end else begin
                    for (kk = 0; kk < 4; kk = kk + 1) begin
                        k = 3 - kk;
                        if (tw[8 + k]) begin
                            child = tr[224 - 64*k +: 32];
                            tp_item[tp_n*IW +: IW] = {lvl + 8'd1, y[18:0], k[1], x[18:0], k[0],
                                                      child, ctx};
                            tp_j[tp_n*8 +: 8] = j[7:0];
                            tp_n = tp_n + 1'b1;
                        end
                    end
                end
                if (!blocked) begin
                    for (k = 0; k < 4; k = k + 1) begin
                        if (tw[k] && !tw[8 + k]) begin
                            cull_id[cull_n*48 +: 48] = {lvl + 8'd1, y[18:0], k[1], x[18:0], k[0]};
                            cl_j[cull_n*8 +: 8] = j[7:0];
                            cull_px[cull_n*32 +: 32] = tr[192 - 64*k +: 32];
                            cull_n = cull_n + 1'b1;
                        end
                    end
                    rel_ctx[rel_n*8 +: 8] = ctx;
                    rel_n = rel_n + 1'b1;
                    n_ret = n_ret + 1'b1;
                end
            end
        end
    end

    /* verilator lint_off UNUSEDSIGNAL */
    wire [191:0] w_in = t_rd[CAP*192 +: 192];
    /* verilator lint_on UNUSEDSIGNAL */
    wire [31:0] n_ops = w_in[79:48];
    wire [63:0] occ_in = {32'd0, ((pl_max1(n_ops) + LN32 - 32'd1) / LN32) * IVL32};
    // The last operation issues an interval before the port frees.
    wire [63:0] roff = occ_in - 64'(IVL) + LAT_W;

    localparam integer REAL = RTL != 0 ? 1 : 0;
    wire ext_free;
    wire [LN-1:0] ext_done_v;
    wire [LN*48-1:0] ext_done_id;
    generate
        if (REAL != 0) begin : g_real
            pl_real_pipe #(
                .KIND(2), .LAT(LAT), .IV(IVL), .LANES(LN), .W(COEF_BITS), .FRAC(COEF_FRAC),
                .SIGNED(COEF_SIGNED), .ROUND(COEF_ROUND), .OVERFLOW(COEF_OVF),
                .PW(PERT_BITS), .PFRAC(PERT_FRAC), .PSIGNED(PERT_SIGNED),
                .FIRST_HEX("et_first.hex"), .STIM_HEX("et.stim.hex"),
                .RESP_HEX("et.resp.hex"), .N_TILES(N_TILES), .N_OPS(N_OPS), .STIM_W(STIM_W),
                .RESP_W(RESP_W), .FLIP(FLIP)
            ) u_real (
                .clk(clk), .rst(rst), .frozen((STALL != 0) && blocked), .issue(in_pop),
                .in_item(in_item), .n_ops(n_ops), .free(ext_free), .done_v(ext_done_v),
                .done_id(ext_done_id));
        end else begin : g_shell
            assign ext_free = 1'b0;
            assign ext_done_v = {LN{1'b0}};
            assign ext_done_id = {LN*48{1'b0}};
        end
    endgenerate

    pl_slot #(.CAP(CAP), .STALL(STALL), .CHAINED(0), .EXT(REAL), .NL(LN)) u_slot (
        .clk(clk), .rst(rst), .count_en(count_en),
        .rdy(rdy), .items(items), .n_ret(n_ret), .stall_now(blocked),
        .in_ok(in_ok), .in_item(in_item), .in_occ(occ_in), .in_roff(roff), .issue(in_pop),
        .ext_free(ext_free), .ext_done_v(ext_done_v), .ext_done_id(ext_done_id),
        .n_busy(n_busy), .n_stalled(n_stalled), .n_starved(n_starved));

    always @(posedge clk) begin
        if (rst) head_next <= 0;
        else if (n_ret != 0 || blocked) head_next <= blocked ? new_next : 2'd0;
    end

`ifdef VERILATOR
    // Events in the model's order: per finished item its pixel pushes, its stack
    // events (pl_contexts), its culls, its retire; then the issue.
    integer p, q;
    always @(posedge clk) begin
        if (!rst) begin
            p = 0;
            q = 0;
            for (j = 0; j < CAP; j = j + 1) begin
                while (p < {24'd0, out_push_n} && {24'd0, px_j[p*8 +: 8]} == j) begin
                    pl_event(now, 3, LOUT, {16'd0, out_push_item[p*IW + 40 +: 48]},
                             out_push_beats[p*32 +: 32], (RANK << 24) | (j << 12) | p);
                    p = p + 1;
                end
                if (j < {24'd0, n_ret}) begin
                    while (q < {24'd0, cull_n} && {24'd0, cl_j[q*8 +: 8]} == j) begin
                        pl_event(now, 12, PART, {16'd0, cull_id[q*48 +: 48]}, cull_px[q*32 +: 32],
                                 (RANK << 24) | (j << 12) | 32'h800 | q);
                        q = q + 1;
                    end
                    pl_event(now, 2, PART, {16'd0, items[j*IW + 40 +: 48]}, 0,
                             (RANK << 24) | (j << 12) | 32'hfff);
                end
            end
            if (in_pop) begin
                pl_event(now, 4, LIN, {16'd0, in_item[40 +: 48]}, 0, (RANK << 24) | (255 << 12));
                pl_event(now, 1, PART, {16'd0, in_item[40 +: 48]}, n_ops,
                         (RANK << 24) | (255 << 12) | 1);
            end
        end
    end
`endif
endmodule
