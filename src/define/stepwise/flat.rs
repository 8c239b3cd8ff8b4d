//! The compiled form of a [`StepProgram`] for evaluation at many states without
//! allocating: every definition's op tree flattened once into instructions over one
//! arena of f64 (column-major slots whose shapes are known at compilation). The state
//! (t, q, q̇) and the folded constants sit at fixed places, every intermediate value has
//! its own slot, and the arena is reused at every state; an index or the transpose of
//! a vector is a view of its operand's slot, not a copy.
//!
//! The arithmetic is the tree interpreter's (`State::op`) operation for operation:
//! elementwise sums and products in the same order, matrix products by nalgebra's own
//! `gemm` on views of the slots (the code `&A * &B` runs), Gauss–Jordan in the same
//! order, so every value is the same bits. What has no allocation-free rule here
//! (pinv, dls, norm, det, matrix powers, a function outside its scalar fast path) goes
//! through the interpreter's own function on matrices copied from the slots, so its
//! value and its message are the same too. `inv()` and `solve()` keep the language's
//! σ_min test: a cheap certificate (‖A‖_F ‖A⁻¹‖_F and the residual A A⁻¹ − I) proves
//! the matrix regular far inside the threshold, and the SVD runs (with its message)
//! only where the certificate does not hold.

use nalgebra::{DMatrix, DMatrixView, DMatrixViewMut};

use super::{call, nlinalg, scalar_binary, scalar_function, JMat, Op, StepProgram, V};
use crate::define::error::Fail;
use crate::define::funcs::Func;
use crate::define::step_model::StepModel;
use crate::define::syntax::BinOp;
use crate::model::RobotModel;

/// A value's place in the arena: offset, rows, columns (column-major).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Slot {
    off: usize,
    rows: usize,
    cols: usize,
}

impl Slot {
    fn len(self) -> usize {
        self.rows * self.cols
    }

    fn end(self) -> usize {
        self.off + self.len()
    }
}

/// One instruction; each writes its `out` slot, which lies after every slot it reads.
#[derive(Clone, Debug)]
enum Ins {
    /// Definition j at this state (evaluated on first use).
    Ensure(usize),
    /// A caller-set input read before it was set.
    Input,
    Builtin {
        slot: usize,
        pos: usize,
        out: Slot,
    },
    /// `M x + c + g` by one Newton–Euler pass.
    InverseDynamics {
        x: Slot,
        out: Slot,
    },
    /// Y at the definitions `v` (q̇_r) and `w` (q̈_r).
    Regressor {
        v: usize,
        w: usize,
        pos: usize,
        out: Slot,
    },
    Neg {
        x: Slot,
        out: Slot,
    },
    Transpose {
        x: Slot,
        out: Slot,
    },
    Bin {
        op: BinOp,
        l: Slot,
        r: Slot,
        pos: usize,
        out: Slot,
    },
    /// A literal: zeros, then each block at its (row, column) offset.
    Literal {
        blocks: Vec<(Slot, usize, usize)>,
        out: Slot,
    },
    Call {
        f: Func,
        args: Vec<Slot>,
        fro: bool,
        pos: usize,
        out: Slot,
    },
}

/// One definition: its instructions and where its value ends up.
#[derive(Clone, Debug)]
struct FlatDef {
    code: Vec<Ins>,
    value: Slot,
}

/// A [`StepProgram`] flattened over one arena.
#[derive(Clone, Debug)]
pub(super) struct Flat {
    defs: Vec<FlatDef>,
    /// The arena at a fresh state: zeros for (t, q, q̇) and the intermediate values,
    /// the constants at their slots.
    init: Vec<f64>,
    n: usize,
    /// The largest Gauss–Jordan tableau and pivot row of an `inv`/`solve`.
    tableau: usize,
    pivot: usize,
}

/// The flattening pass.
struct Builder<'p> {
    prog: &'p StepProgram,
    init: Vec<f64>,
    defs: Vec<FlatDef>,
    tableau: usize,
    pivot: usize,
    /// Every infallible instruction emitted so far, by what it computes, with where it
    /// is (common subexpressions: see [`Builder::emit`]).
    seen: Vec<(Key, Place, Slot)>,
    /// Instructions computed by more than one definition, each moved to a definition of
    /// its own (index `prog.entries.len() + k`), run at most once per state.
    shared: Vec<FlatDef>,
}

/// What an infallible instruction computes: its operation and operand slots (an
/// instruction that cannot fail, so computing it once gives every reader the same bits
/// and no error moves).
#[derive(Clone, Debug, PartialEq)]
enum Key {
    Neg(Slot),
    Transpose(Slot),
    /// `+`, `-` or `*`.
    Bin(BinOp, Slot, Slot),
    Literal(Vec<(Slot, usize, usize)>, (usize, usize)),
    /// sin, cos, exp, atan or abs of a number.
    Scalar(Func, Slot),
}

/// Where an instruction of [`Builder::seen`] is: in a definition's code (definition,
/// position), or moved to a shared definition.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Place {
    Inline(usize, usize),
    Shared(usize),
}

impl Flat {
    /// The program flattened; `None` where some shape is only known at evaluation (the
    /// tree interpreter evaluates such a program).
    pub(super) fn build(prog: &StepProgram) -> Option<Flat> {
        let n = prog.n;
        let mut b = Builder {
            prog,
            init: vec![0.0; 1 + 2 * n],
            defs: Vec::new(),
            tableau: 0,
            pivot: 0,
            seen: Vec::new(),
            shared: Vec::new(),
        };
        for e in &prog.entries {
            let mut code = Vec::new();
            let value = match &e.op {
                Op::Input => {
                    code.push(Ins::Input);
                    b.alloc(e.dims.0, e.dims.1)
                }
                op => b.op(op, &mut code)?,
            };
            if (value.rows, value.cols) != e.dims {
                return None;
            }
            b.defs.push(FlatDef { code, value });
        }
        b.defs.append(&mut b.shared);
        Some(Flat {
            defs: b.defs,
            init: b.init,
            n,
            tableau: b.tableau,
            pivot: b.pivot,
        })
    }

    /// How many instructions are shared between definitions (`entries`: the
    /// program's definitions, which come first).
    #[cfg(test)]
    pub(super) fn shared_count(&self, entries: usize) -> usize {
        self.defs.len() - entries
    }

    /// A machine over `model` at no state yet.
    pub(super) fn machine<'a>(
        &'a self,
        prog: &'a StepProgram,
        model: &'a RobotModel,
    ) -> Machine<'a> {
        Machine {
            flat: self,
            prog,
            model: StepModel::new(model, &prog.slots),
            arena: self.init.clone(),
            done: vec![false; self.defs.len()],
            y: Vec::new(),
            y_done: false,
            tableau: vec![0.0; self.tableau],
            pivot: vec![0.0; self.pivot],
        }
    }
}

impl Builder<'_> {
    fn alloc(&mut self, rows: usize, cols: usize) -> Slot {
        let off = self.init.len();
        self.init.resize(off + rows * cols, 0.0);
        Slot { off, rows, cols }
    }

    fn scalar(off: usize) -> Slot {
        Slot {
            off,
            rows: 1,
            cols: 1,
        }
    }

    /// The slot of an op's value, its instructions appended to `code` (operands first,
    /// in the interpreter's order).
    fn op(&mut self, op: &Op, code: &mut Vec<Ins>) -> Option<Slot> {
        let n = self.prog.n;
        let column = |off| Slot {
            off,
            rows: n,
            cols: 1,
        };
        Some(match op {
            Op::Const(m) => {
                let s = self.alloc(m.nrows(), m.ncols());
                self.init[s.off..s.end()].copy_from_slice(m.as_slice());
                s
            }
            Op::Time => Self::scalar(0),
            Op::Q(i) => Self::scalar(1 + i),
            Op::Qd(i) => Self::scalar(1 + n + i),
            Op::QVec => column(1),
            Op::QdVec => column(1 + n),
            Op::BuiltinSlot(slot, pos, dims) => {
                let (r, c) = (*dims)?;
                let out = self.alloc(r, c);
                code.push(Ins::Builtin {
                    slot: *slot,
                    pos: *pos,
                    out,
                });
                out
            }
            Op::Entry(j) => {
                code.push(Ins::Ensure(*j));
                self.defs.get(*j)?.value
            }
            Op::Input => return None,
            Op::InverseDynamics(x) => {
                let x = self.op(x, code)?;
                let out = self.alloc(n, 1);
                code.push(Ins::InverseDynamics { x, out });
                out
            }
            Op::Regressor(v, w, pos) => self.regressor(v, w, *pos, code)?,
            Op::Neg(x) => {
                let x = self.op(x, code)?;
                self.emit(
                    Key::Neg(x),
                    (x.rows, x.cols),
                    |out| Ins::Neg { x, out },
                    code,
                )
            }
            Op::Transpose(x) => self.transpose(x, code)?,
            Op::Bin(b, l, r, pos) => self.binary(*b, l, r, *pos, code)?,
            Op::Matrix(blocks, nr, nc) => self.literal(blocks, (*nr, *nc), code)?,
            Op::Index(x, i, j) => {
                let x = self.op(x, code)?;
                Self::scalar(x.off + j * x.rows + i)
            }
            Op::Call(f, args, fro, pos, dims) => self.call(*f, args, *fro, *pos, *dims, code)?,
        })
    }

    /// A literal's blocks (in order), then the literal.
    fn literal(
        &mut self,
        blocks: &[(Op, usize, usize)],
        (nr, nc): (usize, usize),
        code: &mut Vec<Ins>,
    ) -> Option<Slot> {
        let mut slots = Vec::with_capacity(blocks.len());
        for (b, r0, c0) in blocks {
            slots.push((self.op(b, code)?, *r0, *c0));
        }
        let key = Key::Literal(slots.clone(), (nr, nc));
        let make = |out| Ins::Literal { blocks: slots, out };
        Some(self.emit(key, (nr, nc), make, code))
    }

    fn regressor(&mut self, v: &Op, w: &Op, pos: usize, code: &mut Vec<Ins>) -> Option<Slot> {
        let (Op::Entry(v), Op::Entry(w)) = (v, w) else {
            return None;
        };
        let r = self.prog.regressor.as_ref()?;
        let out = self.alloc(r.n, r.p);
        code.push(Ins::Regressor {
            v: *v,
            w: *w,
            pos,
            out,
        });
        Some(out)
    }

    /// A vector's transpose is the same column-major data: a view; a matrix's a copy.
    fn transpose(&mut self, x: &Op, code: &mut Vec<Ins>) -> Option<Slot> {
        let x = self.op(x, code)?;
        if x.rows == 1 || x.cols == 1 {
            return Some(Slot {
                off: x.off,
                rows: x.cols,
                cols: x.rows,
            });
        }
        let make = |out| Ins::Transpose { x, out };
        Some(self.emit(Key::Transpose(x), (x.cols, x.rows), make, code))
    }

    /// `l op r` with the shape of its value (`None` for shapes the interpreter would
    /// not combine).
    fn binary(
        &mut self,
        op: BinOp,
        l: &Op,
        r: &Op,
        pos: usize,
        code: &mut Vec<Ins>,
    ) -> Option<Slot> {
        let (l, r) = (self.op(l, code)?, self.op(r, code)?);
        let both = l.len() == 1 && r.len() == 1;
        let shape = match op {
            _ if both => (1, 1),
            BinOp::Add | BinOp::Sub if (l.rows, l.cols) == (r.rows, r.cols) => (l.rows, l.cols),
            BinOp::Mul if l.len() == 1 => (r.rows, r.cols),
            BinOp::Mul if r.len() == 1 => (l.rows, l.cols),
            BinOp::Mul if l.cols == r.rows => (l.rows, r.cols),
            BinOp::Div | BinOp::Pow if r.len() == 1 => (l.rows, l.cols),
            _ => return None,
        };
        let make = |out| Ins::Bin { op, l, r, pos, out };
        if matches!(op, BinOp::Add | BinOp::Sub | BinOp::Mul) {
            return Some(self.emit(Key::Bin(op, l, r), shape, make, code));
        }
        let out = self.alloc(shape.0, shape.1);
        code.push(make(out));
        Some(out)
    }

    fn call(
        &mut self,
        f: Func,
        args: &[Op],
        fro: bool,
        pos: usize,
        dims: Option<(usize, usize)>,
        code: &mut Vec<Ins>,
    ) -> Option<Slot> {
        let mut slots = Vec::with_capacity(args.len());
        for a in args {
            slots.push(self.op(a, code)?);
        }
        let (r, c) = dims?;
        if matches!(f, Func::Inv | Func::Solve) {
            let a = slots[0];
            let m = match f {
                Func::Solve if slots.get(1)?.rows != a.rows => return None,
                Func::Solve => slots[1].cols,
                _ => 0,
            };
            let width = 2 * a.rows + m;
            self.tableau = self.tableau.max(a.rows * width);
            self.pivot = self.pivot.max(width);
        }
        let pure = matches!(
            f,
            Func::Sin | Func::Cos | Func::Exp | Func::Atan | Func::Abs
        );
        let scalar = match slots.as_slice() {
            [x] if pure && x.len() == 1 && (r, c) == (1, 1) => Some(*x),
            _ => None,
        };
        let make = |out| Ins::Call {
            f,
            args: slots,
            fro,
            pos,
            out,
        };
        if let Some(x) = scalar {
            return Some(self.emit(Key::Scalar(f, x), (1, 1), make, code));
        }
        let out = self.alloc(r, c);
        code.push(make(out));
        Some(out)
    }

    /// An infallible instruction computing `key` into a new slot of `shape` (`make`
    /// builds it for its slot), emitted once: where an earlier one computes the same
    /// operation on the same slots, that one moves to a shared definition, ensured at
    /// both places (its operands are computed before either place, so they hold the
    /// same values at both), and its slot is the value.
    fn emit(
        &mut self,
        key: Key,
        shape: (usize, usize),
        make: impl FnOnce(Slot) -> Ins,
        code: &mut Vec<Ins>,
    ) -> Slot {
        let base = self.prog.entries.len();
        let Some(k) = self.seen.iter().position(|(s, ..)| *s == key) else {
            let out = self.alloc(shape.0, shape.1);
            let place = Place::Inline(self.defs.len(), code.len());
            self.seen.push((key, place, out));
            code.push(make(out));
            return out;
        };
        let (_, place, out) = self.seen[k];
        let h = match place {
            Place::Shared(h) => h,
            Place::Inline(d, at) => {
                let h = self.shared.len();
                let home = if d == self.defs.len() {
                    &mut code[at]
                } else {
                    &mut self.defs[d].code[at]
                };
                let ins = std::mem::replace(home, Ins::Ensure(base + h));
                self.shared.push(FlatDef {
                    code: vec![ins],
                    value: out,
                });
                self.seen[k].1 = Place::Shared(h);
                h
            }
        };
        code.push(Ins::Ensure(base + h));
        out
    }
}

/// A [`Flat`] program bound to a model, at one state at a time.
pub(super) struct Machine<'a> {
    flat: &'a Flat,
    prog: &'a StepProgram,
    model: StepModel<'a>,
    arena: Vec<f64>,
    /// Whether each definition's slot holds its value at this state.
    done: Vec<bool>,
    /// Y at this state (column-major), once computed.
    y: Vec<f64>,
    y_done: bool,
    tableau: Vec<f64>,
    pivot: Vec<f64>,
}

impl Machine<'_> {
    /// Moves to (t, q, q̇): forgets every value of the previous state.
    pub(super) fn set_state(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        let n = self.flat.n;
        self.arena[0] = t;
        self.arena[1..1 + n].copy_from_slice(q);
        self.arena[1 + n..1 + 2 * n].copy_from_slice(qd);
        self.done.iter_mut().for_each(|d| *d = false);
        self.y_done = false;
        self.model.clear();
    }

    /// The built-ins' model of the machine.
    pub(super) fn step_model(&self) -> &StepModel<'_> {
        &self.model
    }

    /// The time of the state [s].
    pub(super) fn time(&self) -> f64 {
        self.arena[0]
    }

    /// Sets definition `i` (an input) to `value` (column-major) at this state.
    pub(super) fn set_input(&mut self, i: usize, value: &[f64]) {
        let s = self.flat.defs[i].value;
        self.arena[s.off..s.end()].copy_from_slice(value);
        self.done[i] = true;
    }

    /// Definition `i` at this state (column-major), checked finite where it is computed.
    pub(super) fn get(&mut self, i: usize) -> Result<&[f64], Fail> {
        let s = self.flat.defs[i].value;
        if !self.done[i] {
            self.run(i)?;
            if let Some(bad) = self.arena[s.off..s.end()].iter().find(|x| !x.is_finite()) {
                self.done[i] = false;
                return Err(Fail::new(
                    0,
                    format!("the value is not a finite number ({bad})"),
                ));
            }
        }
        Ok(&self.arena[s.off..s.end()])
    }

    /// Evaluates definition `i` (and what it reads) unless it is already at this state.
    fn run(&mut self, i: usize) -> Result<(), Fail> {
        if self.done[i] {
            return Ok(());
        }
        let flat = self.flat;
        for ins in &flat.defs[i].code {
            self.exec(ins)?;
        }
        self.done[i] = true;
        Ok(())
    }

    fn exec(&mut self, ins: &Ins) -> Result<(), Fail> {
        let n = self.flat.n;
        match ins {
            // The flag tested here: most readers find the definition done.
            Ins::Ensure(j) if self.done[*j] => {}
            Ins::Ensure(j) => return self.run(*j),
            Ins::Input => return Err(Fail::new(0, "an input without a value at this state")),
            Ins::Builtin { slot, pos, out } => {
                let (lo, hi) = self.arena.split_at_mut(out.off);
                let (q, qd) = (&lo[1..1 + n], &lo[1 + n..1 + 2 * n]);
                let m = self
                    .model
                    .value(*slot, q, qd)
                    .map_err(|m| Fail::new(*pos, m))?;
                hi[..out.len()].copy_from_slice(m.as_slice());
            }
            Ins::InverseDynamics { x, out } => {
                let (lo, hi) = self.arena.split_at_mut(out.off);
                let (q, qd) = (&lo[1..1 + n], &lo[1 + n..1 + 2 * n]);
                let x = &lo[x.off..x.end()];
                self.model
                    .inverse_dynamics_into(q, qd, x, &mut hi[..out.len()]);
            }
            Ins::Regressor { v, w, pos, out } => self.regressor(*v, *w, *pos, *out)?,
            Ins::Neg { x, out } => {
                let (lo, hi) = self.arena.split_at_mut(out.off);
                for (o, a) in hi.iter_mut().zip(&lo[x.off..x.end()]) {
                    *o = -a;
                }
            }
            Ins::Transpose { x, out } => {
                let (lo, hi) = self.arena.split_at_mut(out.off);
                for j in 0..x.cols {
                    for i in 0..x.rows {
                        hi[i * out.rows + j] = lo[x.off + j * x.rows + i];
                    }
                }
            }
            Ins::Bin { op, l, r, pos, out } => self.binary(*op, *l, *r, *pos, *out)?,
            Ins::Literal { blocks, out } => {
                let (lo, hi) = self.arena.split_at_mut(out.off);
                hi[..out.len()].iter_mut().for_each(|x| *x = 0.0);
                for (b, r0, c0) in blocks {
                    for j in 0..b.cols {
                        for i in 0..b.rows {
                            hi[(c0 + j) * out.rows + r0 + i] = lo[b.off + j * b.rows + i];
                        }
                    }
                }
            }
            Ins::Call {
                f,
                args,
                fro,
                pos,
                out,
            } => self.call(*f, args, *fro, *pos, *out)?,
        }
        Ok(())
    }

    /// Y(q, q̇, q̇_r, q̈_r), computed once per state.
    fn regressor(&mut self, v: usize, w: usize, pos: usize, out: Slot) -> Result<(), Fail> {
        if !self.y_done {
            self.run(v)?;
            self.run(w)?;
            let n = self.flat.n;
            let (sv, sw) = (self.flat.defs[v].value, self.flat.defs[w].value);
            let a = &self.arena;
            let r = self
                .prog
                .regressor
                .as_ref()
                .expect("lowered with a regressor");
            let y = r.at(
                &a[1..1 + n],
                &a[1 + n..1 + 2 * n],
                &a[sv.off..sv.end()],
                &a[sw.off..sw.end()],
            );
            if y.iter().any(|x| !x.is_finite()) {
                return Err(Fail::new(
                    pos,
                    "the regressor Y is not a finite number here",
                ));
            }
            self.y.clear();
            self.y.extend_from_slice(y.as_slice());
            self.y_done = true;
        }
        self.arena[out.off..out.end()].copy_from_slice(&self.y);
        Ok(())
    }

    /// `l op r` into `out`: [`super::binary`]'s operations on the slots.
    fn binary(&mut self, op: BinOp, l: Slot, r: Slot, pos: usize, out: Slot) -> Result<(), Fail> {
        let (lo, hi) = self.arena.split_at_mut(out.off);
        let (a, b, o) = (
            &lo[l.off..l.end()],
            &lo[r.off..r.end()],
            &mut hi[..out.len()],
        );
        if a.len() == 1 && b.len() == 1 {
            o[0] = scalar_binary(op, a[0], b[0], pos)?;
            return Ok(());
        }
        match op {
            BinOp::Add => o
                .iter_mut()
                .zip(a.iter().zip(b))
                .for_each(|(o, (x, y))| *o = x + y),
            BinOp::Sub => o
                .iter_mut()
                .zip(a.iter().zip(b))
                .for_each(|(o, (x, y))| *o = x - y),
            BinOp::Mul if a.len() == 1 => o.iter_mut().zip(b).for_each(|(o, y)| *o = y * a[0]),
            BinOp::Mul if b.len() == 1 => o.iter_mut().zip(a).for_each(|(o, x)| *o = x * b[0]),
            BinOp::Mul => product(a, l, b, r, o),
            BinOp::Div if b[0] == 0.0 => return Err(Fail::new(pos, "division by zero")),
            BinOp::Div => o.iter_mut().zip(a).for_each(|(o, x)| *o = x / b[0]),
            BinOp::Pow => {
                let m = DMatrix::from_column_slice(l.rows, l.cols, a);
                let p = super::power(m, b[0], pos)?;
                o.copy_from_slice(p.as_slice());
            }
        }
        Ok(())
    }

    /// A function into `out`: numbers by [`scalar_function`], `inv`/`solve` by
    /// [`Machine::inverse`], the rest by the interpreter's [`call`].
    fn call(
        &mut self,
        f: Func,
        args: &[Slot],
        fro: bool,
        pos: usize,
        out: Slot,
    ) -> Result<(), Fail> {
        let (lo, hi) = self.arena.split_at_mut(out.off);
        let o = &mut hi[..out.len()];
        let scalars = args.len() <= 2 && args.iter().all(|s| s.len() == 1);
        if scalars && !matches!(f, Func::Inv | Func::Solve) {
            let y = match args {
                [x] => scalar_function(f, &[V::S(lo[x.off])]),
                [y, x] => scalar_function(f, &[V::S(lo[y.off]), V::S(lo[x.off])]),
                _ => None,
            };
            if let Some(y) = y {
                o[0] = y;
                return Ok(());
            }
        }
        let square = args.first().is_some_and(|a| a.rows == a.cols);
        if matches!(f, Func::Inv | Func::Solve) && square {
            return inverse(f, args, pos, lo, o, (&mut self.tableau, &mut self.pivot));
        }
        let vals = args
            .iter()
            .map(|s| {
                V::M(DMatrix::from_column_slice(
                    s.rows,
                    s.cols,
                    &lo[s.off..s.end()],
                ))
            })
            .collect();
        match call(f, vals, fro, pos)? {
            V::S(x) => o[0] = x,
            v => o.copy_from_slice(v.view().as_slice()),
        }
        Ok(())
    }
}

/// `A B` into `o` (A `l`, B `r`, column-major): nalgebra's own product, operation for
/// operation. Where some dimension of A or of the product is at most 5 (all the shapes
/// of a robot's law), nalgebra's gemm runs column by column the gemv
/// `y = (1·a_0) b_0j`, then `y = (1·a_k) b_kj + 1·y` for k = 1, 2, …; multiplying by 1
/// is exact, so the loop below gives the same bits without the views and the stride
/// bookkeeping. Larger products go through nalgebra (matrixmultiply, another order).
fn product(a: &[f64], l: Slot, b: &[f64], r: Slot, o: &mut [f64]) {
    let (m, k) = (l.rows, l.cols);
    if m > 5 && k > 5 && r.cols > 5 || k == 0 {
        let av = DMatrixView::from_slice(a, m, k);
        let bv = DMatrixView::from_slice(b, r.rows, r.cols);
        av.mul_to(&bv, &mut DMatrixViewMut::from_slice(o, m, r.cols));
        return;
    }
    for (oj, bj) in o.chunks_exact_mut(m).zip(b.chunks_exact(k)) {
        for (y, x) in oj.iter_mut().zip(&a[..m]) {
            *y = x * bj[0];
        }
        for (ak, bk) in a.chunks_exact(m).zip(bj).skip(1) {
            for (y, x) in oj.iter_mut().zip(ak) {
                *y += x * bk; // y + ab = ab + y: IEEE addition commutes
            }
        }
    }
}

/// `inv(A)` or `solve(A, B)` into `o`: Gauss–Jordan on [A | B | I] (the A⁻¹ B columns
/// are those of [`super::gauss_jordan`] on [A | B], bit for bit: the pivots read A's
/// columns only and every row operation acts column by column), then the language's
/// regularity test, by certificate or by SVD.
fn inverse(
    f: Func,
    args: &[Slot],
    pos: usize,
    lo: &[f64],
    o: &mut [f64],
    (tab, pivot): (&mut [f64], &mut [f64]),
) -> Result<(), Fail> {
    let a = args[0];
    let n = a.rows;
    let b = (f == Func::Solve).then(|| args[1]);
    let m = b.map_or(0, |b| b.cols);
    let width = 2 * n + m;
    let av = &lo[a.off..a.end()];
    for i in 0..n {
        let row = &mut tab[i * width..(i + 1) * width];
        for j in 0..n {
            row[j] = av[j * n + i];
        }
        if let Some(b) = b {
            for j in 0..m {
                row[n + j] = lo[b.off + j * n + i];
            }
        }
        for j in 0..n {
            row[n + m + j] = if i == j { 1.0 } else { 0.0 };
        }
    }
    nlinalg::gauss_jordan_rows(&mut tab[..n * width], n, width, &mut pivot[..width]);
    if !certainly_regular(av, n, tab, width, n + m) {
        let what = if f == Func::Inv {
            "inv()"
        } else {
            "solve(A, b)"
        };
        let am = DMatrix::from_column_slice(n, n, av);
        nlinalg::check_regular(what, &JMat::from_values(&am), pos)?;
    }
    let (first, cols) = if f == Func::Inv { (n, n) } else { (n, m) };
    for j in 0..cols {
        for i in 0..n {
            o[j * n + i] = tab[i * width + first + j];
        }
    }
    Ok(())
}

/// Whether A (n×n, column-major) is proven regular by X ≈ A⁻¹ (the tableau's columns
/// from `first`): [`nlinalg::regular_by_inverse`].
fn certainly_regular(a: &[f64], n: usize, tab: &[f64], width: usize, first: usize) -> bool {
    nlinalg::regular_by_inverse(a, n, |i, j| tab[i * width + first + j])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_small_product_is_bit_for_bit_nalgebras() {
        // Every shape from 1×1·1×1 to 7×7·7×7 (the larger ones through nalgebra's
        // matrixmultiply path), entries of mixed signs and magnitudes, zeros and −0.
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            match seed % 11 {
                0 => 0.0,
                1 => -0.0,
                k => ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi(k as i32 - 6),
            }
        };
        for m in 1..=7 {
            for k in 1..=7 {
                for n in 1..=7 {
                    let a = DMatrix::from_fn(m, k, |_, _| next());
                    let b = DMatrix::from_fn(k, n, |_, _| next());
                    let want = &a * &b;
                    let mut o = vec![f64::NAN; m * n];
                    let slot = |rows, cols| Slot { off: 0, rows, cols };
                    product(a.as_slice(), slot(m, k), b.as_slice(), slot(k, n), &mut o);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&o), bits(want.as_slice()), "{m}×{k} · {k}×{n}");
                }
            }
        }
    }
}
