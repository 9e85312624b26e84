//! The spatial index: a uniform grid of square cells (a cell list) over the
//! arena, holding which robots and which food slots lie in each cell.
//!
//! What it owns: cell membership only. Positions stay in `world`; the grid
//! is an index over them that the predictor and the controller query so
//! that one prediction looks at the robots of the 3 x 3 cells around a
//! robot (and the items of a block as wide as the camera sees) instead of
//! the whole arena.
//!
//! Why it is exact: the cell side `h` is at least the largest distance at
//! which two robots interact (IR reach, or contact reach plus obstacle
//! awareness; `Config::obstacle_range`). Two robots in cells that are not
//! neighbours are then more than `h` apart in x or in y, so nothing can
//! happen between them before one of them crosses into a new cell. Items
//! are seen from further (`Config::food_range`, the camera), so food
//! queries look `food_rings` cells each way, enough whole cells to span
//! that range. A robot's crossing of a cell boundary is itself predicted
//! ([`Grid::next_crossing`]) and becomes an event (`Event::CellCross`) that
//! moves the robot to its new cell and re-predicts it against its new
//! neighbourhood. Membership changes only by index arithmetic (the cell
//! next door in the direction of motion), never by re-flooring a position,
//! so rounding cannot make a robot oscillate between two cells.
//!
//! With one cell (`k = 1`) the grid is a plain list of everything and no
//! crossing is ever predicted: the paper's 15 robots use that.
//!
//! Each robot's entry in its cell also carries a copy of its trajectory
//! (`Member`: position at `t_ref`, velocity, `t_ref`), kept equal to the
//! robot's by `set_motion`. A prediction tests every neighbour's
//! trajectory before it needs anything else of it, and with the copies
//! those tests read a few contiguous arrays instead of one scattered robot
//! each (at 150,000 robots, a cache miss per neighbour).

use crate::geometry::Vec2;

/// Cells per side above which the grid stops growing (memory bound: two
/// `Vec` headers per cell).
const MAX_CELLS_PER_SIDE: usize = 4096;

/// A robot as its cell holds it: its id and a copy of its trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Member {
    pub id: u32,
    pub p: Vec2,
    pub v: Vec2,
    pub t_ref: f64,
}

impl Member {
    /// Position at `t`, bit for bit the robot's own (`Robot::pos`).
    #[inline]
    pub fn pos(&self, t: f64) -> Vec2 {
        crate::world::position_at(self.p, self.v, self.t_ref, t)
    }
}

/// Cell list over the square `[0, side]^2`.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Cells per side.
    pub k: usize,
    /// Cell side, `side / k`.
    pub h: f64,
    /// How many cells each way a food query looks (`food_near`): 1 when
    /// the cell is at least the camera's range, more when robot cells are
    /// sized for the shorter obstacle range.
    pub food_rings: usize,
    robots: Vec<Vec<Member>>,
    /// Each cell's food slots as a linked list (`NO_SLOT`-terminated): a
    /// cell costs 4 bytes for food, not a `Vec` header, and most cells
    /// hold no item (at 150,000 robots the grid has a million cells).
    food_head: Vec<u32>,
    food_next: Vec<u32>,
    robot_cell: Vec<u32>,
    /// Each robot's index in its cell's members: `set_motion` writes a
    /// robot's copy at every change of motion, and a nest cell can hold a
    /// dozen robots.
    robot_at: Vec<u32>,
    food_cell: Vec<u32>,
}

/// The cells of a block, rows then columns, one step at a time: the walk
/// [`MembersNear`] and [`FoodNear`] share.
struct BlockWalk {
    k: usize,
    /// The block's columns `x0..=x1` and last row `y1`.
    x0: usize,
    x1: usize,
    y1: usize,
    /// The cell being given.
    at: (usize, usize),
}

impl BlockWalk {
    /// The cells within `rings` cells of `cell` (a square block, clipped
    /// to the arena), from its first.
    fn around(k: usize, cell: u32, rings: usize) -> Self {
        let (cx, cy) = (cell as usize % k, cell as usize / k);
        let x0 = cx.saturating_sub(rings);
        let y0 = cy.saturating_sub(rings);
        BlockWalk {
            k,
            x0,
            x1: (cx + rings).min(k - 1),
            y1: (cy + rings).min(k - 1),
            at: (x0, y0),
        }
    }

    /// The index of the cell at `at`.
    #[inline]
    fn cell(&self) -> usize {
        self.at.1 * self.k + self.at.0
    }

    /// Moves to the next cell and gives its index, or `None` past the last.
    #[inline]
    fn advance(&mut self) -> Option<usize> {
        let (mut x, mut y) = self.at;
        if x < self.x1 {
            x += 1;
        } else if y < self.y1 {
            (x, y) = (self.x0, y + 1);
        } else {
            return None;
        }
        self.at = (x, y);
        Some(self.cell())
    }
}

/// The members of a 3 x 3 block of cells, by cell (rows, then columns),
/// then by insertion ([`Grid::members_near`]). Written out rather than as
/// nested `flat_map`s: every prediction walks one, and the nested adapters
/// cost more than the members' own tests.
pub struct MembersNear<'a> {
    cells: &'a [Vec<Member>],
    walk: BlockWalk,
    /// What is left of the current cell's members.
    members: std::slice::Iter<'a, Member>,
}

impl<'a> Iterator for MembersNear<'a> {
    type Item = &'a Member;

    #[inline]
    fn next(&mut self) -> Option<&'a Member> {
        loop {
            if let Some(m) = self.members.next() {
                return Some(m);
            }
            self.members = self.cells[self.walk.advance()?].iter();
        }
    }
}

/// The food slots of a block of cells, by cell (rows, then columns), then
/// down each cell's list ([`Grid::food_near`]): a searcher's prediction
/// walks 25 cells, most of them empty, so the walk is written out.
pub struct FoodNear<'a> {
    head: &'a [u32],
    next: &'a [u32],
    walk: BlockWalk,
    /// The next slot of the current cell, or `NO_SLOT`.
    slot: u32,
}

impl Iterator for FoodNear<'_> {
    type Item = usize;

    #[inline]
    fn next(&mut self) -> Option<usize> {
        loop {
            if self.slot != NO_SLOT {
                let s = self.slot as usize;
                self.slot = self.next[s];
                return Some(s);
            }
            self.slot = self.head[self.walk.advance()?];
        }
    }
}

/// The end of a cell's food list.
const NO_SLOT: u32 = u32::MAX;

impl Grid {
    /// The number of cells per side for an arena of `side` with cells no
    /// smaller than `min_cell`, `target_cell` wide if possible.
    pub fn cells_per_side(side: f64, min_cell: f64, target_cell: f64) -> usize {
        let h = target_cell.max(min_cell);
        let k = (side / h).floor();
        if k.is_finite() && k >= 1.0 {
            (k as usize).min(MAX_CELLS_PER_SIDE)
        } else {
            1
        }
    }

    /// An empty grid of `k x k` cells over `[0, side]^2`, whose food
    /// queries reach `food_reach` (the camera's range, or the touching
    /// distance if that is longer) from anywhere in a robot's cell.
    pub fn new(side: f64, k: usize, n_robots: usize, n_food: usize, food_reach: f64) -> Self {
        let k = k.max(1);
        let h = side / k as f64;
        // The fewest whole cells spanning the reach; an item further off in
        // x or in y than that many cells is out of reach.
        let mut food_rings = (food_reach / h).ceil().max(1.0).min(k as f64) as usize;
        while food_rings < k && (food_rings as f64) * h < food_reach {
            food_rings += 1;
        }
        Grid {
            k,
            h,
            food_rings,
            robots: vec![Vec::new(); k * k],
            food_head: vec![NO_SLOT; k * k],
            food_next: vec![NO_SLOT; n_food],
            robot_cell: vec![0; n_robots],
            robot_at: vec![0; n_robots],
            food_cell: vec![0; n_food],
        }
    }

    /// The cell holding point `p` (clamped into the arena).
    pub fn cell_of(&self, p: Vec2) -> u32 {
        let ix = self.axis_index(p.x);
        let iy = self.axis_index(p.y);
        (iy * self.k + ix) as u32
    }

    fn axis_index(&self, x: f64) -> usize {
        if self.k == 1 {
            return 0;
        }
        let i = (x / self.h).floor();
        if i.is_nan() || i < 0.0 {
            0
        } else {
            (i as usize).min(self.k - 1)
        }
    }

    pub fn robot_cell(&self, i: usize) -> u32 {
        self.robot_cell[i]
    }

    pub fn food_cell(&self, slot: usize) -> u32 {
        self.food_cell[slot]
    }

    /// Puts robot `i`, on the trajectory `(p, v, t_ref)`, in `cell`.
    pub fn insert_robot(&mut self, i: usize, cell: u32, (p, v, t_ref): (Vec2, Vec2, f64)) {
        self.robot_cell[i] = cell;
        let id = i as u32;
        let members = &mut self.robots[cell as usize];
        self.robot_at[i] = members.len() as u32;
        members.push(Member { id, p, v, t_ref });
    }

    pub fn move_robot(&mut self, i: usize, to: u32) {
        let (cell, at) = self.place_of(i);
        let m = self.robots[cell].swap_remove(at);
        if let Some(moved) = self.robots[cell].get(at) {
            self.robot_at[moved.id as usize] = at as u32;
        }
        if self.robots[cell].is_empty() {
            // Free an empty cell's buffer: over a long run robots visit
            // most cells, and kept buffers would grow memory with them.
            self.robots[cell] = Vec::new();
        }
        self.insert_robot(i, to, (m.p, m.v, m.t_ref));
    }

    /// Robot `i`'s trajectory changed: its cell's copy follows.
    pub fn set_motion(&mut self, i: usize, p: Vec2, v: Vec2, t_ref: f64) {
        let (cell, at) = self.place_of(i);
        let m = &mut self.robots[cell][at];
        (m.p, m.v, m.t_ref) = (p, v, t_ref);
    }

    /// Robot `i`'s entry, for the invariant checks.
    pub fn member(&self, i: usize) -> &Member {
        let (cell, at) = self.place_of(i);
        &self.robots[cell][at]
    }

    /// Robot `i`'s cell and its index there.
    fn place_of(&self, i: usize) -> (usize, usize) {
        let (cell, at) = (self.robot_cell[i] as usize, self.robot_at[i] as usize);
        debug_assert_eq!(self.robots[cell][at].id, i as u32, "member of its cell");
        (cell, at)
    }

    pub fn insert_food(&mut self, slot: usize, cell: u32) {
        self.food_cell[slot] = cell;
        self.food_next[slot] = self.food_head[cell as usize];
        self.food_head[cell as usize] = slot as u32;
    }

    pub fn move_food(&mut self, slot: usize, to: u32) {
        let from = self.food_cell[slot] as usize;
        let next = self.food_next[slot];
        if self.food_head[from] == slot as u32 {
            self.food_head[from] = next;
        } else {
            let mut at = self.food_head[from];
            while self.food_next[at as usize] != slot as u32 {
                at = self.food_next[at as usize];
                assert!(at != NO_SLOT, "food slot {slot} is not in its cell");
            }
            self.food_next[at as usize] = next;
        }
        self.insert_food(slot, to);
    }

    /// The food slots in `cell` (the walk `FoodNear` writes out, kept as
    /// its test's reference).
    #[cfg(test)]
    fn food_in(&self, cell: usize) -> impl Iterator<Item = usize> + '_ {
        let first = Some(self.food_head[cell]).filter(|&s| s != NO_SLOT);
        std::iter::successors(first, move |&s| {
            Some(self.food_next[s as usize]).filter(|&n| n != NO_SLOT)
        })
        .map(|s| s as usize)
    }

    /// The cells of the 3 x 3 block around `cell` that lie in the arena.
    pub fn neighbourhood(&self, cell: u32) -> impl Iterator<Item = usize> + '_ {
        self.block(cell, 1)
    }

    /// The cells within `rings` cells of `cell` (a square block) that lie
    /// in the arena.
    fn block(&self, cell: u32, rings: usize) -> impl Iterator<Item = usize> + '_ {
        let k = self.k;
        let (cx, cy) = (cell as usize % k, cell as usize / k);
        let xs = cx.saturating_sub(rings)..=(cx + rings).min(k - 1);
        let ys = cy.saturating_sub(rings)..=(cy + rings).min(k - 1);
        ys.flat_map(move |y| xs.clone().map(move |x| y * k + x))
    }

    /// Robots in the 3 x 3 block around `cell` (order: by cell, then by
    /// insertion; callers that need an order-free result break ties by id).
    pub fn robots_near(&self, cell: u32) -> impl Iterator<Item = usize> + '_ {
        self.members_near(cell).map(|m| m.id as usize)
    }

    /// The same robots as [`Grid::robots_near`], with their trajectories.
    pub fn members_near(&self, cell: u32) -> MembersNear<'_> {
        let walk = BlockWalk::around(self.k, cell, 1);
        MembersNear {
            cells: &self.robots,
            members: self.robots[walk.cell()].iter(),
            walk,
        }
    }

    /// Food slots in the block around `cell` that holds every item within
    /// the food reach (`Grid::new`) of a robot in `cell`: `food_rings`
    /// cells each way.
    pub fn food_near(&self, cell: u32) -> FoodNear<'_> {
        let walk = BlockWalk::around(self.k, cell, self.food_rings);
        FoodNear {
            head: &self.food_head,
            next: &self.food_next,
            slot: self.food_head[walk.cell()],
            walk,
        }
    }

    /// Robots that may see an item in `cell` before leaving their cells:
    /// those in the block [`Grid::food_near`] searches, seen from the
    /// item's side.
    pub fn robots_near_food(&self, cell: u32) -> impl Iterator<Item = usize> + '_ {
        self.block(cell, self.food_rings)
            .flat_map(move |c| self.robots[c].iter().map(|m| m.id as usize))
    }

    /// When a robot in `cell`, at `p` at time `t_ref` with velocity `v`,
    /// next crosses a boundary of its cell, and the cell it enters. Walls
    /// are never crossed (no cell beyond them), so a robot in an edge cell
    /// heading into the wall has no crossing on that axis.
    pub fn next_crossing(&self, cell: u32, p: Vec2, v: Vec2, t_ref: f64) -> Option<(f64, u32)> {
        if self.k == 1 {
            return None;
        }
        let k = self.k;
        let (cx, cy) = (cell as usize % k, cell as usize / k);
        let axis = |c: usize, x: f64, vx: f64| -> Option<(f64, usize)> {
            if vx > 0.0 && c + 1 < k {
                Some((t_ref + ((c + 1) as f64 * self.h - x) / vx, c + 1))
            } else if vx < 0.0 && c > 0 {
                Some((t_ref + (c as f64 * self.h - x) / vx, c - 1))
            } else {
                None
            }
        };
        let sx = axis(cx, p.x, v.x);
        let sy = axis(cy, p.y, v.y);
        // x before y on an exact tie (a corner): the y crossing follows at
        // the same instant from the new cell.
        match (sx, sy) {
            (Some((tx, nx)), Some((ty, _))) if tx <= ty => Some((tx, (cy * k + nx) as u32)),
            (_, Some((ty, ny))) => Some((ty, (ny * k + cx) as u32)),
            (Some((tx, nx)), None) => Some((tx, (cy * k + nx) as u32)),
            (None, None) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbourhood_is_clipped_at_the_walls() {
        let g = Grid::new(4.0, 4, 0, 0, 1.0);
        assert_eq!(g.neighbourhood(0).collect::<Vec<_>>(), vec![0, 1, 4, 5]);
        assert_eq!(g.neighbourhood(5).count(), 9);
        assert_eq!(
            g.neighbourhood(15).collect::<Vec<_>>(),
            vec![10, 11, 14, 15]
        );
    }

    #[test]
    fn crossings_follow_the_motion() {
        let g = Grid::new(4.0, 4, 0, 0, 1.0);
        let c = g.cell_of(Vec2::new(0.5, 0.5));
        assert_eq!(c, 0);
        // Moving +x at 0.1 m/s from x = 0.5: boundary x = 1 at t = 5.
        let (t, to) = g
            .next_crossing(c, Vec2::new(0.5, 0.5), Vec2::new(0.1, 0.0), 0.0)
            .unwrap();
        assert!((t - 5.0).abs() < 1e-12);
        assert_eq!(to, 1);
        // Into the wall: no crossing.
        assert!(g
            .next_crossing(c, Vec2::new(0.5, 0.5), Vec2::new(-0.1, 0.0), 0.0)
            .is_none());
        // One cell: never.
        let one = Grid::new(4.0, 1, 0, 0, 1.0);
        assert!(one
            .next_crossing(0, Vec2::new(0.5, 0.5), Vec2::new(0.1, 0.1), 0.0)
            .is_none());
    }

    #[test]
    fn membership_moves() {
        let mut g = Grid::new(4.0, 4, 2, 1, 1.0);
        let still = (Vec2::zeros(), Vec2::zeros(), 0.0);
        g.insert_robot(0, 0, still);
        g.insert_robot(1, 5, still);
        g.insert_food(0, 10);
        assert_eq!(g.robots_near(0).collect::<Vec<_>>(), vec![0, 1]);
        g.move_robot(1, 15);
        assert_eq!(g.robots_near(0).collect::<Vec<_>>(), vec![0]);
        assert_eq!(g.food_near(15).collect::<Vec<_>>(), vec![0]);
        g.move_food(0, 0);
        assert_eq!(g.food_near(15).count(), 0);
        assert_eq!(g.food_cell(0), 0);
        // A cell's list loses its head, middle or tail item alike.
        let mut g = Grid::new(4.0, 4, 0, 4, 1.0);
        for slot in 0..4 {
            g.insert_food(slot, 5);
        }
        let left = |g: &mut Grid, slot: usize| {
            g.move_food(slot, 15);
            let mut v: Vec<usize> = g.food_in(5).collect();
            v.sort_unstable();
            v
        };
        assert_eq!(left(&mut g, 2), vec![0, 1, 3]);
        assert_eq!(left(&mut g, 3), vec![0, 1]);
        assert_eq!(left(&mut g, 0), vec![1]);
        assert_eq!(left(&mut g, 1), Vec::<usize>::new());
        assert_eq!(g.food_in(15).count(), 4);
    }

    /// Every robot's kept index finds it in its cell after any sequence of
    /// moves (a swap-remove moves the cell's last member into the gap).
    #[test]
    fn each_robot_is_found_at_its_index() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 40;
        let mut g = Grid::new(4.0, 4, n, 0, 1.0);
        for i in 0..n {
            let still = (Vec2::new(i as f64, 0.0), Vec2::zeros(), 0.0);
            g.insert_robot(i, rng.random_range(0..16), still);
        }
        for _ in 0..5_000 {
            let i = rng.random_range(0..n);
            g.move_robot(i, rng.random_range(0..16));
            let (p, v) = (Vec2::new(rng.random(), rng.random()), Vec2::zeros());
            g.set_motion(i, p, v, 1.0);
            for j in 0..n {
                let m = g.member(j);
                assert_eq!(m.id as usize, j);
            }
            assert_eq!(g.member(i).p, p);
            // The block's members, cell by cell, as the cells hold them
            // (empty cells too: robots crowd into a few).
            let c = rng.random_range(0..16);
            let want: Vec<&Member> = g.neighbourhood(c).flat_map(|c| &g.robots[c]).collect();
            assert_eq!(g.members_near(c).collect::<Vec<_>>(), want);
        }
        let total: usize = (0..16).map(|c| g.robots[c].len()).sum();
        assert_eq!(total, n);
        let one = Grid::new(4.0, 1, 2, 0, 1.0);
        assert_eq!(one.members_near(0).count(), 0);
    }

    /// Cells smaller than the camera's range: food queries widen to as
    /// many rings as the reach spans, and exactly that many.
    #[test]
    fn food_queries_span_the_food_reach() {
        // 10 cells of 0.4 m: a 0.5 m reach needs 2 rings, 0.8 m needs 2,
        // 0.81 m needs 3, and a reach longer than the arena is capped.
        for (reach, rings) in [(0.3, 1), (0.5, 2), (0.8, 2), (0.81, 3), (9.0, 10)] {
            assert_eq!(Grid::new(4.0, 10, 0, 0, reach).food_rings, rings, "{reach}");
        }
        let mut g = Grid::new(4.0, 10, 0, 2, 0.5);
        g.insert_food(0, g.cell_of(Vec2::new(1.0, 1.0))); // cell (2, 2)
        g.insert_food(1, g.cell_of(Vec2::new(2.2, 1.0))); // cell (5, 2)
        let from = |x: f64| {
            g.food_near(g.cell_of(Vec2::new(x, 1.0)))
                .collect::<Vec<_>>()
        };
        assert_eq!(from(0.1), vec![0]); // cell (0, 2): two cells off
        assert_eq!(from(1.7), vec![0, 1]); // cell (4, 2)
        assert_eq!(from(3.0), vec![1]); // cell (7, 2)
        assert!(from(3.9).is_empty()); // cell (9, 2): four cells off

        // The same block seen from the item's side: who may see item 0.
        let still = (Vec2::zeros(), Vec2::zeros(), 0.0);
        let mut g = Grid::new(4.0, 10, 3, 0, 0.5);
        for (i, x) in [0.1, 1.7, 2.1].into_iter().enumerate() {
            g.insert_robot(i, g.cell_of(Vec2::new(x, 1.0)), still);
        }
        let item = g.cell_of(Vec2::new(1.0, 1.0));
        assert_eq!(g.robots_near_food(item).collect::<Vec<_>>(), vec![0, 1]);
    }

    /// The food walk gives each block's slots cell by cell and down each
    /// cell's list, as the nested walk over `block` and `food_in` does,
    /// with items piled in a few cells and moved about.
    #[test]
    fn food_near_walks_the_block_in_order() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 60;
        let mut g = Grid::new(4.0, 10, 0, n, 0.5);
        for s in 0..n {
            g.insert_food(s, rng.random_range(0..30));
        }
        for _ in 0..3_000 {
            g.move_food(rng.random_range(0..n), rng.random_range(0..100));
            let c = rng.random_range(0..100);
            let want: Vec<usize> = g
                .block(c, g.food_rings)
                .flat_map(|c| g.food_in(c))
                .collect();
            assert_eq!(g.food_near(c).collect::<Vec<_>>(), want);
        }
    }
}
