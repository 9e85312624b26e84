//! The kernel's chases for items, for `analysis legs`: every capture that
//! ended in a grab or in a loss to another robot, grouped by item, says who
//! else was making for the same item when it began and who set off for it
//! while it went on; and the departures from Wait say how they bunch in
//! time. The model's finite version races departures for the items in
//! view one by one (`model::Options::chases`, docs/model.md 13.2
//! "Chases"): these are the kernel's side of that account.

use std::collections::BTreeMap;

/// Chases and departures from this time on (s): the first trips leave the
/// start lattice together, which the model does not race.
pub const FROM_S: f64 = 60.0;

/// Departures within this long (s) before a chase that began at its trip's
/// start are "beside" it.
const BESIDE_S: f64 = 10.0;

/// Bunching windows (s either side of a departure).
const WINDOWS_S: [f64; 3] = [2.0, 5.0, 10.0];

/// One capture that ended in a grab (`won`) or a loss to another robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chase {
    pub item: u64,
    pub start: f64,
    pub end: f64,
    pub won: bool,
    /// Begun at its trip's start (an item in view as it left).
    pub at_start: bool,
}

/// The chases and departures of runs, summed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChaseTally {
    /// By [sighted while searching, at the trip's start]: chases, lost,
    /// others already making for the item when it began (and of them
    /// those begun at their trip's start), others that set off for it
    /// while it went on (and of them at their trip's start).
    n: [u64; 2],
    lost: [u64; 2],
    ahead: [u64; 2],
    ahead_at_start: [u64; 2],
    joined: [u64; 2],
    joined_at_start: [u64; 2],
    /// Chases begun at the trip's start, and the departures in the
    /// `BESIDE_S` before each: making at their start for the same item,
    /// for another, or for none.
    beside_of: u64,
    beside: [u64; 3],
    /// Departures, and the others within each of `WINDOWS_S` of them; the
    /// seconds counted.
    departures: u64,
    bunched: [u64; 3],
    seconds: f64,
}

impl ChaseTally {
    /// One run's tally: its chases and departure times, those from `FROM_S`
    /// on, over a mission of `duration` seconds.
    pub fn of_run(chases: &[Chase], departures: &[f64], duration: f64) -> Self {
        let mut t = Self {
            seconds: (duration - FROM_S).max(0.0),
            ..Self::default()
        };
        let chases: Vec<Chase> = chases
            .iter()
            .copied()
            .filter(|c| c.start >= FROM_S)
            .collect();
        let mut by_item: BTreeMap<u64, Vec<Chase>> = BTreeMap::new();
        for c in &chases {
            by_item.entry(c.item).or_default().push(*c);
        }
        for list in by_item.values() {
            for (i, c) in list.iter().enumerate() {
                let k = usize::from(c.at_start);
                t.n[k] += 1;
                t.lost[k] += u64::from(!c.won);
                for (j, o) in list.iter().enumerate() {
                    if i == j {
                        continue;
                    }
                    if o.start <= c.start && o.end > c.start {
                        t.ahead[k] += 1;
                        t.ahead_at_start[k] += u64::from(o.at_start);
                    } else if o.start > c.start && o.start <= c.end {
                        t.joined[k] += 1;
                        t.joined_at_start[k] += u64::from(o.at_start);
                    }
                }
            }
        }
        // A departure's chase at its start begins at its departure.
        let at_start_of = |d: f64| {
            chases
                .iter()
                .find(|o| o.at_start && (o.start - d).abs() <= crate::legs::AT_START_S)
        };
        for c in chases.iter().filter(|c| c.at_start) {
            t.beside_of += 1;
            for &d in departures
                .iter()
                .filter(|d| **d < c.start - 1e-9 && **d >= c.start - BESIDE_S)
            {
                let k = match at_start_of(d) {
                    Some(o) if o.item == c.item => 0,
                    Some(_) => 1,
                    None => 2,
                };
                t.beside[k] += 1;
            }
        }
        for &a in departures.iter().filter(|a| **a >= FROM_S) {
            t.departures += 1;
            for (k, w) in WINDOWS_S.iter().enumerate() {
                let near = departures.iter().filter(|b| (**b - a).abs() < *w).count();
                t.bunched[k] += near.saturating_sub(1) as u64;
            }
        }
        t
    }

    pub fn add(&mut self, o: &Self) {
        for k in 0..2 {
            self.n[k] += o.n[k];
            self.lost[k] += o.lost[k];
            self.ahead[k] += o.ahead[k];
            self.ahead_at_start[k] += o.ahead_at_start[k];
            self.joined[k] += o.joined[k];
            self.joined_at_start[k] += o.joined_at_start[k];
        }
        self.beside_of += o.beside_of;
        for k in 0..3 {
            self.beside[k] += o.beside[k];
            self.bunched[k] += o.bunched[k];
        }
        self.departures += o.departures;
        self.seconds += o.seconds;
    }

    /// The report's lines, beside the model's chances that a departure
    /// beside a robot making for an item makes for the same one and for
    /// another (`TripLegs::beside_a_target`).
    pub fn report(&self, beside_model: (f64, f64)) -> String {
        let mut out = format!("chases for items from {FROM_S:.0} s on (captures that ended in a grab or a loss to another robot):");
        for (k, name) in [
            (1, "begun at the trip's start"),
            (0, "sighted while searching"),
        ] {
            let n = self.n[k].max(1) as f64;
            out += &format!(
                " {name} {}, {:.1} % lost, others already making for the item {:.3} ({:.3} of them from their trip's start), others setting off for it meanwhile {:.3} ({:.3});",
                self.n[k],
                100.0 * self.lost[k] as f64 / n,
                self.ahead[k] as f64 / n,
                self.ahead_at_start[k] as f64 / n,
                self.joined[k] as f64 / n,
                self.joined_at_start[k] as f64 / n,
            );
        }
        out.pop();
        out.push('\n');
        let beside: u64 = self.beside.iter().sum();
        let share = |k: usize| 100.0 * self.beside[k] as f64 / beside.max(1) as f64;
        let (s1, s2) = beside_model;
        out += &format!(
            "departures in the {BESIDE_S:.0} s before one that left for an item in view ({} of them, {beside} departures): making for the same item {:.1} %, another {:.1} %, none {:.1} %; model {:.1} / {:.1} / {:.1} %\n",
            self.beside_of,
            share(0),
            share(1),
            share(2),
            100.0 * s1,
            100.0 * s2,
            100.0 * (1.0 - s1 - s2)
        );
        let n = self.departures.max(1) as f64;
        let rate = self.departures as f64 / self.seconds.max(1e-9);
        out += &format!(
            "departures bunch: {} at {rate:.4}/s; others within {} s either side",
            self.departures,
            WINDOWS_S.map(|w| format!("{w:.0}")).join(" / ")
        );
        let seen: Vec<String> = self
            .bunched
            .iter()
            .map(|b| format!("{:.2}", *b as f64 / n))
            .collect();
        let poisson: Vec<String> = WINDOWS_S
            .iter()
            .map(|w| format!("{:.2}", 2.0 * w * rate))
            .collect();
        out += &format!(
            " {} (a Poisson stream {})\n",
            seen.join(" / "),
            poisson.join(" / ")
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chase(item: u64, start: f64, end: f64, won: bool, at_start: bool) -> Chase {
        Chase {
            item,
            start,
            end,
            won,
            at_start,
        }
    }

    #[test]
    fn chases_are_grouped_by_item_and_departures_bunch() {
        // Item 1: a searcher from 100 s, overtaken by a departure at 102 s
        // that grabs it at 106 s, while a third sets off at 104 s. Item 2:
        // a departure alone at 103 s. Before FROM_S: ignored.
        let chases = [
            chase(1, 100.0, 106.0, false, false),
            chase(1, 102.0, 106.0, true, true),
            chase(1, 104.0, 106.0, false, true),
            chase(2, 103.0, 108.0, true, true),
            chase(1, 10.0, 12.0, true, true),
        ];
        let departures = [10.0, 90.0, 102.0, 103.0, 104.0];
        let t = ChaseTally::of_run(&chases, &departures, 160.0);
        assert_eq!(t.n, [1, 3]);
        assert_eq!(t.lost, [1, 1]);
        // The searcher: nobody ahead, two set off meanwhile (both from
        // their start); the departure at 102 s: the searcher ahead, the
        // one at 104 s meanwhile; at 104 s: both ahead; item 2: alone.
        assert_eq!(t.ahead, [0, 3]);
        assert_eq!(t.ahead_at_start, [0, 1]);
        assert_eq!((t.joined, t.joined_at_start), ([2, 1], [2, 1]));
        // Beside the at-start chases: at 102 s none (90 s is 12 s
        // before); at 103 s the one at 102 s (another item); at 104 s
        // those at 102 s (the same) and 103 s (another).
        assert_eq!(t.beside_of, 3);
        assert_eq!(t.beside, [1, 2, 0]);
        // Bunching from 60 s on (90, 102, 103, 104 s): within 2 s 0, 1,
        // 2, 1 others; within 5 and 10 s 0, 2, 2, 2.
        assert_eq!(t.departures, 4);
        assert_eq!(t.bunched, [4, 6, 6]);
        let mut sum = t.clone();
        sum.add(&t);
        assert_eq!(sum.n, [2, 6]);
        assert_eq!(sum.seconds, 200.0);
        assert!(t.report((0.2, 0.3)).contains("model 20.0 / 30.0 / 50.0 %"));
    }
}
