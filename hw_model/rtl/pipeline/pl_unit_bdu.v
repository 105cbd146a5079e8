`timescale 1ns / 1ps
// The binary-depth unit's slot with a shell in it (docs/hardware.md §Dependent steps):
// each pixel is a chain of n depth cells (bdu_ops of pixels.hex) in one of INFL
// contexts bound to the lanes, which serve their contexts round robin, so a context
// issues once every slot = ceil(INFL / lanes) * interval cycles and a cell waits for
// the last one's latency at the next slot: the pixel holds its context
// max(n, 1) * ceil(max(latency, 1) / slot) * slot cycles (charge::depth_duration). The
// unit takes an item a cycle; results leave oldest first into bdu_to_rs (the spans).
//
// RTL = 1 puts the unit's reference RTL in the slot (pl_real_bdu): a lane per pixel,
// its searches in sequence, the real unit deciding when the pixel is done.
module pl_unit_bdu #(
    parameter integer RTL = 0,
    parameter integer LAT = 3,
    parameter integer IV = 1,
    parameter integer LANES = 2,
    parameter integer INFL = 8,
    parameter integer STALL = 1,
    parameter integer D_OUT = 8,
    parameter integer BEAT_W = 512,
    parameter integer FIELD_BITS = 64,
    parameter integer N_PIXELS = 1,
    parameter integer RANK = 2,
    // RTL = 1: the unit's reference RTL in the slot (pl_real_bdu), its formats, tree and
    // depth parameters and the frame's searches (FLIP inverts one expected bit).
    parameter integer COEF_BITS = 48,
    parameter integer COEF_FRAC = 40,
    parameter integer COEF_SIGNED = 1,
    parameter integer COEF_ROUND = 0,
    parameter integer COEF_OVF = 1,
    parameter integer PERT_BITS = 48,
    parameter integer PERT_FRAC = 24,
    parameter integer PERT_SIGNED = 1,
    parameter integer PERT_ROUND = 0,
    parameter integer PERT_OVF = 1,
    parameter integer NMAX = 1,
    parameter integer NB = 1,
    parameter integer PB = 6,
    parameter integer DEPTH_LEVELS = 12,
    parameter integer LB = 8,
    parameter integer RENORM = 0,
    parameter integer N_OPS = 1,
    parameter integer FLIP = 0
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
    output wire [63:0]         n_busy,
    output wire [63:0]         n_stalled,
    output wire [63:0]         n_starved
);
`include "pl_defs.vh"
    localparam integer CAP = INFL < 1 ? 1 : INFL;
    localparam integer LN = LANES < 1 ? 1 : (LANES > CAP ? CAP : LANES);
    localparam integer IVL = IV < 1 ? 1 : IV;
    localparam integer SLOT = ((CAP + LN - 1) / LN) * IVL;
    localparam integer LAT1 = LAT < 1 ? 1 : LAT;
    localparam integer WAIT = ((LAT1 + SLOT - 1) / SLOT) * SLOT;
    localparam integer PART = 3, LIN = 3, LOUT = 4;


    wire [CAP-1:0] rdy;
    wire [CAP*IW-1:0] items;
    wire [(CAP+1)*32-1:0] addr;
    wire [(CAP+1)*176-1:0] rd;
    genvar g;
    generate
        for (g = 0; g < CAP; g = g + 1) begin : g_a
            assign addr[g*32 +: 32] = items[g*IW + 8 +: 32];
        end
    endgenerate
    assign addr[CAP*32 +: 32] = in_item[8 +: 32];
    pl_rom #(.W(176), .N(N_PIXELS), .NAME("pixels.hex"), .NR(CAP+1)) u_rom (
        .addr(addr), .data(rd));
    assign out_push_item = items;

    integer j;
    reg [31:0] occ, b;
    reg blocked;
    always @* begin
        occ = out_occ_ap;
        b = 0;
        out_push_n = 0;
        out_push_beats = 0;
        blocked = 0;
        for (j = 0; j < CAP; j = j + 1) begin
            if (!blocked && {24'd0, out_push_n} == j && rdy[j]) begin
                b = pl_beats(64'd64 + {32'd0, rd[j*176 + 64 +: 32]} * (32 + 2 * FIELD_BITS), BEAT_W);
                if (occ + b <= D_OUT || occ == 0) begin
                    out_push_beats[j*32 +: 32] = b;
                    occ = occ + b;
                    out_push_n = out_push_n + 1'b1;
                end else begin
                    blocked = 1;
                end
            end
        end
    end

    wire [31:0] n_ops = rd[CAP*176 + 96 +: 32];
    wire [63:0] roff = {32'd0, pl_max1(n_ops)} * WAIT;

    localparam integer REAL = RTL != 0 ? 1 : 0;
    wire ext_free;
    wire [LN-1:0] ext_done_v;
    wire [LN*48-1:0] ext_done_id;
    generate
        if (REAL != 0) begin : g_real
            pl_real_bdu #(
                .LANES(LN), .W(COEF_BITS), .FRAC(COEF_FRAC), .SIGNED(COEF_SIGNED),
                .ROUND(COEF_ROUND), .OVERFLOW(COEF_OVF), .PW(PERT_BITS), .PFRAC(PERT_FRAC),
                .PSIGNED(PERT_SIGNED), .PROUND(PERT_ROUND), .POVERFLOW(PERT_OVF),
                .NMAX(NMAX), .NB(NB), .PB(PB), .LEVELS(DEPTH_LEVELS), .LB(LB),
                .RENORM(RENORM), .N_PIXELS(N_PIXELS), .N_OPS(N_OPS), .FLIP(FLIP)
            ) u_real (
                .clk(clk), .rst(rst), .frozen((STALL != 0) && blocked), .issue(in_pop),
                .in_item(in_item), .free(ext_free), .done_v(ext_done_v),
                .done_id(ext_done_id));
        end else begin : g_shell
            assign ext_free = 1'b0;
            assign ext_done_v = {LN{1'b0}};
            assign ext_done_id = {LN*48{1'b0}};
        end
    endgenerate

    pl_slot #(.CAP(CAP), .STALL(STALL), .CHAINED(1), .EXT(REAL), .NL(LN)) u_slot (
        .clk(clk), .rst(rst), .count_en(count_en),
        .rdy(rdy), .items(items), .n_ret(out_push_n), .stall_now(blocked),
        .in_ok(in_ok), .in_item(in_item), .in_occ(64'd1), .in_roff(roff), .issue(in_pop),
        .ext_free(ext_free), .ext_done_v(ext_done_v), .ext_done_id(ext_done_id),
        .n_busy(n_busy), .n_stalled(n_stalled), .n_starved(n_starved));

    pl_unit_events #(.CAP(CAP), .INFL(INFL), .PART(PART), .LIN(LIN), .LOUT(LOUT),
                     .RANK(RANK)) u_events (
        .clk(clk), .rst(rst), .now(now), .out_push_n(out_push_n), .items(items),
        .out_push_beats(out_push_beats), .in_pop(in_pop), .in_id(in_item[40 +: 48]),
        .n_ops(n_ops));
endmodule
