// Shared definitions of the pipeline top (docs/hardware.md §Timing model): an item on a
// link, the payload sizes of src/timing/charge.rs, and the event interface the bench
// code uses. Included inside modules.

// An item on a link: {id[47:0] (level << 40 | y << 20 | x), line[31:0] (its record in
// tiles.hex or pixels.hex), ctx[7:0] (the traversal context of a tile)}.
localparam integer IW = 88;

// ceil(bits / width), at least one beat (charge::beats).
function automatic [31:0] pl_beats(input [63:0] bits, input [31:0] width);
    reg [63:0] b;
    begin
        b = (bits + {32'd0, width} - 64'd1) / {32'd0, width};
        pl_beats = (b == 64'd0) ? 32'd1 : b[31:0];
    end
endfunction

// Bytes of `bits` (charge::bytes).
function automatic [63:0] pl_bytes(input [63:0] bits);
    pl_bytes = (bits + 64'd7) >> 3;
endfunction

// max(v, 1).
function automatic [31:0] pl_max1(input [31:0] v);
    pl_max1 = (v == 32'd0) ? 32'd1 : v;
endfunction

`ifdef VERILATOR
// Bench code, not synthesized: the C++ harness collects each event (events.hex's
// fields) with an order key within its cycle (the model's part order).
import "DPI-C" function void pl_event(input longint cycle, input int kind,
                                      input int part, input longint item,
                                      input int arg, input int key);
// A real unit's result against the bit-accurate model's: the unit (0 the coefficient
// transformer, ...), the operation's line in its stimulus, whether they are equal.
import "DPI-C" function void pl_check(input int unit, input longint op, input int ok);
// A real unit's lane took an operation (the line of its stimulus): the harness times
// each operation from this to its pl_check (the unit's latency) and the takes of a lane
// apart (its interval).
import "DPI-C" function void pl_take(input int unit, input int lane, input longint op);
`endif
