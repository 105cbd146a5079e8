// Fixed-point operations of one format, bit for bit as docs/fixed-point.md defines them:
// the exact result is formed in a wider integer, rounded to the format's LSB (ROUND:
// 0 trn, 1 rnd, 2 rnd_conv), then brought into the word (OVERFLOW: 0 wrap, 1 sat).
//
// Include this inside a module that declares the parameters W (word bits), SIGNED (1:
// two's complement, 0: unsigned), ROUND and OVERFLOW. Every function is combinational,
// and every shift amount is a constant at its call site. Operations across formats
// (casts, products) are the modules fx_requant, fx_cast and fx_mul.

localparam FX_E = W + 3;                       // holds any sum or negation exactly
localparam signed [FX_E-1:0] FX_ONE  = 1;
localparam signed [FX_E-1:0] FX_ZERO = 0;

// A word as an exact integer (sign- or zero-extended).
function signed [FX_E-1:0] fx_ext;
    input [W-1:0] fx_x;
    begin
        if (SIGNED != 0)
            fx_ext = {{(FX_E - W){fx_x[W-1]}}, fx_x};
        else
            fx_ext = {{(FX_E - W){1'b0}}, fx_x};
    end
endfunction

// A rounded exact integer into the word: in range as it is, otherwise wrapped (the low W
// bits) or saturated to the nearest end.
function [W-1:0] fx_fit;
    input signed [FX_E-1:0] fx_q;
    reg signed [FX_E-1:0] fx_lo, fx_hi;
    begin
        if (SIGNED != 0) begin
            fx_lo = -(FX_ONE <<< (W - 1));
            fx_hi = (FX_ONE <<< (W - 1)) - FX_ONE;
        end else begin
            fx_lo = FX_ZERO;
            fx_hi = (FX_ONE <<< W) - FX_ONE;
        end
        if (fx_q < fx_lo)
            fx_fit = (OVERFLOW != 0) ? fx_lo[W-1:0] : fx_q[W-1:0];
        else if (fx_q > fx_hi)
            fx_fit = (OVERFLOW != 0) ? fx_hi[W-1:0] : fx_q[W-1:0];
        else
            fx_fit = fx_q[W-1:0];
    end
endfunction

// fx_x + fx_y (both of this format).
function [W-1:0] fx_add;
    input [W-1:0] fx_x, fx_y;
    begin
        fx_add = fx_fit(fx_ext(fx_x) + fx_ext(fx_y));
    end
endfunction

// -fx_x.
function [W-1:0] fx_neg;
    input [W-1:0] fx_x;
    begin
        fx_neg = fx_fit(-fx_ext(fx_x));
    end
endfunction

// |fx_x|.
function [W-1:0] fx_abs;
    input [W-1:0] fx_x;
    reg signed [FX_E-1:0] fx_v;
    begin
        fx_v = fx_ext(fx_x);
        fx_abs = fx_fit((fx_v < FX_ZERO) ? -fx_v : fx_v);
    end
endfunction

// max(fx_x, 0): a square term's contribution to the sign-aware bound.
function [W-1:0] fx_max0;
    input [W-1:0] fx_x;
    begin
        fx_max0 = (fx_ext(fx_x) < FX_ZERO) ? {W{1'b0}} : fx_x;
    end
endfunction

// fx_x < 0 (never for an unsigned format).
function fx_isneg;
    input [W-1:0] fx_x;
    begin
        fx_isneg = (SIGNED != 0) && fx_x[W-1];
    end
endfunction

// fx_x * 2^-fx_n (fx_n >= 1, a constant), rounded as ROUND says.
function [W-1:0] fx_shr;
    input [W-1:0] fx_x;
    input integer fx_n;
    reg signed [FX_E-1:0] fx_v, fx_q, fx_r, fx_half;
    reg fx_up;
    begin
        fx_v = fx_ext(fx_x);
        fx_q = fx_v >>> fx_n;
        fx_r = fx_v & ((FX_ONE <<< fx_n) - FX_ONE);
        fx_half = FX_ONE <<< (fx_n - 1);
        case (ROUND)
            1:       fx_up = (fx_r >= fx_half);
            2:       fx_up = (fx_r > fx_half) || ((fx_r == fx_half) && fx_q[0]);
            default: fx_up = 1'b0;
        endcase
        fx_shr = fx_fit(fx_q + (fx_up ? FX_ONE : FX_ZERO));
    end
endfunction

// fx_x if fx_pos, else -fx_x: a sign +-1 of eq. (9) and of the depth step.
function [W-1:0] fx_sgn;
    input [W-1:0] fx_x;
    input fx_pos;
    begin
        fx_sgn = fx_pos ? fx_x : fx_neg(fx_x);
    end
endfunction
