`timescale 1ns / 1ps
// A work image (a `$readmemh` file of the trace directory given by the `+trace=DIR`
// plusarg) with NR combinational read ports: the work the timing model replays, which
// the pipeline reads by line (docs/simulate.md §Trace).
module pl_rom #(
    parameter integer W = 32,
    parameter integer N = 1,
    parameter NAME = "tiles.hex",
    parameter integer NR = 1
) (
    input  wire [NR*32-1:0] addr,
    output wire [NR*W-1:0]  data
);
    reg [W-1:0] mem [0:N-1];
    genvar g;
    generate
        for (g = 0; g < NR; g = g + 1) begin : g_rd
            wire [31:0] a = addr[g*32 +: 32];
            assign data[g*W +: W] = (a < N) ? mem[a] : {W{1'b0}};
        end
    endgenerate
`ifndef SYNTHESIS
    reg [8*1024-1:0] dir, path;
    initial begin
        if ($value$plusargs("trace=%s", dir)) begin
            $sformat(path, "%0s/%0s", dir, NAME);
            $readmemh(path, mem);
        end
    end
`endif
endmodule
