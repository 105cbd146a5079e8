`timescale 1ns / 1ps
// The slot of a pipelined unit with a shell in it: the coefficient transformer
// (KIND 0) or the perturbation max unit (KIND 1) (docs/hardware.md §Timing model). An
// item (a tile, standing for its four children) of n operations (ct_ops, pmu_ops of
// tiles.hex) occupies the issue port ceil(max(n, 1) / lanes) * interval cycles and is
// ready latency cycles after its last operation issues; finished items leave in order
// into the output link while it has room for their beats (the children's coefficient
// sets; out of the perturbation max unit their bounds too).
//
// RTL = 1 puts the unit's reference RTL in the slot (pl_real_pipe for the coefficient
// transformer, pl_real_seq for the perturbation max unit): the item's operations go
// through the real unit, which decides when it is done; the unit's formats and the
// frame's operation count come with it (COEF_*, PERT_*, N_OPS, STIM_W, RESP_W, the
// tree's NMAX, NB and PB; FLIP inverts one expected bit, to see the check fail).
module pl_unit_pipe #(
    parameter integer KIND = 0,
    parameter integer RTL = 0,
    parameter integer LAT = 2,
    parameter integer IV = 1,
    parameter integer LANES = 4,
    parameter integer INFL = 4,
    parameter integer STALL = 1,
    parameter integer D_OUT = 4,
    parameter integer BEAT_W = 512,
    parameter integer COEF_BITS = 48,
    parameter integer PERT_BITS = 48,
    parameter integer N_TILES = 1,
    parameter integer PART = 0,
    parameter integer LIN = 0,
    parameter integer LOUT = 1,
    parameter integer RANK = 5,
    parameter integer COEF_FRAC = 40,
    parameter integer COEF_SIGNED = 1,
    parameter integer COEF_ROUND = 0,
    parameter integer COEF_OVF = 1,
    parameter integer N_OPS = 1,
    parameter integer STIM_W = 522,
    parameter integer RESP_W = 480,
    parameter integer FLIP = 0,
    parameter integer PERT_FRAC = 24,
    parameter integer PERT_SIGNED = 1,
    parameter integer PERT_ROUND = 0,
    parameter integer PERT_OVF = 1,
    parameter integer NMAX = 4,
    parameter integer NB = 3,
    parameter integer PB = 6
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
    // The parameters in 64-bit arithmetic.
    localparam [63:0] LAT_W = 64'(LAT);
    localparam integer CAP = INFL < 1 ? 1 : INFL;
    localparam integer LN = LANES < 1 ? 1 : LANES;
    localparam integer IVL = IV < 1 ? 1 : IV;
    localparam [31:0] LN32 = LN, IVL32 = IVL;

    localparam integer REAL = RTL != 0 ? 1 : 0;

    wire [CAP-1:0] rdy;
    wire [CAP*IW-1:0] items;
    wire [CAP*192-1:0] w_rd;
    // Records read whole, fields used in part.
    /* verilator lint_off UNUSEDSIGNAL */
    wire [191:0] w_in;
    /* verilator lint_on UNUSEDSIGNAL */
    wire [(CAP+1)*32-1:0] addr;
    genvar g;
    generate
        for (g = 0; g < CAP; g = g + 1) begin : g_a
            assign addr[g*32 +: 32] = items[g*IW + 8 +: 32];
        end
    endgenerate
    assign addr[CAP*32 +: 32] = in_item[8 +: 32];
    wire [(CAP+1)*192-1:0] rd;
    pl_rom #(.W(192), .N(N_TILES), .NAME("tiles.hex"), .NR(CAP+1)) u_rom (
        .addr(addr), .data(rd));
    assign w_rd = rd[CAP*192-1:0];
    assign w_in = rd[CAP*192 +: 192];
    assign out_push_item = items;

    // Output beats of a finished tile.
    /* verilator lint_off UNUSEDSIGNAL */
    function automatic [31:0] out_beats(input [191:0] w);
        reg [63:0] bits;
        begin
            bits = 64'd64 + {32'd0, w[143:112]} * 64'd10 * COEF_BITS;
            if (KIND == 1) bits = bits + {32'd0, w[111:80]} * PERT_BITS;
            out_beats = pl_beats(bits, BEAT_W);
        end
    endfunction
    /* verilator lint_on UNUSEDSIGNAL */

    integer j;
    reg [31:0] occ, b;
    reg blocked;
    always @* begin
        occ = out_occ_ap;
        b = 0;
        out_push_n = 0;
        blocked = 0;
        out_push_beats = 0;
        for (j = 0; j < CAP; j = j + 1) begin
            if (!blocked && {24'd0, out_push_n} == j && rdy[j]) begin
                b = out_beats(w_rd[j*192 +: 192]);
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

    wire [31:0] n_ops = (KIND == 1) ? w_in[111:80] : w_in[143:112];
    wire [63:0] occ_in = {32'd0, ((pl_max1(n_ops) + LN32 - 32'd1) / LN32) * IVL32};
    // The last operation issues an interval before the port frees.
    wire [63:0] roff = occ_in - 64'(IVL) + LAT_W;

    wire ext_free;
    wire [LN-1:0] ext_done_v;
    wire [LN*48-1:0] ext_done_id;
    generate
        if (REAL != 0 && KIND == 1) begin : g_real_seq
            pl_real_seq #(
                .LANES(LN), .W(COEF_BITS), .FRAC(COEF_FRAC), .SIGNED(COEF_SIGNED),
                .ROUND(COEF_ROUND), .OVERFLOW(COEF_OVF), .PW(PERT_BITS), .PFRAC(PERT_FRAC),
                .PSIGNED(PERT_SIGNED), .PROUND(PERT_ROUND), .POVERFLOW(PERT_OVF),
                .NMAX(NMAX), .NB(NB), .PB(PB), .N_TILES(N_TILES), .N_OPS(N_OPS), .FLIP(FLIP)
            ) u_real (
                .clk(clk), .rst(rst), .frozen((STALL != 0) && blocked), .issue(in_pop),
                .in_item(in_item), .n_ops(n_ops), .free(ext_free), .done_v(ext_done_v),
                .done_id(ext_done_id));
        end else if (REAL != 0) begin : g_real
            pl_real_pipe #(
                .KIND(0), .LAT(LAT), .IV(IVL), .LANES(LN), .W(COEF_BITS), .FRAC(COEF_FRAC),
                .SIGNED(COEF_SIGNED), .ROUND(COEF_ROUND), .OVERFLOW(COEF_OVF),
                .FIRST_HEX("ct_first.hex"), .STIM_HEX("ct.stim.hex"),
                .RESP_HEX("ct.resp.hex"), .N_TILES(N_TILES), .N_OPS(N_OPS), .STIM_W(STIM_W),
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
        .rdy(rdy), .items(items), .n_ret(out_push_n), .stall_now(blocked),
        .in_ok(in_ok), .in_item(in_item), .in_occ(occ_in), .in_roff(roff), .issue(in_pop),
        .ext_free(ext_free), .ext_done_v(ext_done_v), .ext_done_id(ext_done_id),
        .n_busy(n_busy), .n_stalled(n_stalled), .n_starved(n_starved));

    pl_unit_events #(.CAP(CAP), .INFL(INFL), .PART(PART), .LIN(LIN), .LOUT(LOUT),
                     .RANK(RANK)) u_events (
        .clk(clk), .rst(rst), .now(now), .out_push_n(out_push_n), .items(items),
        .out_push_beats(out_push_beats), .in_pop(in_pop), .in_id(in_item[40 +: 48]),
        .n_ops(n_ops));
endmodule
