//! The rate equations for a finite swarm: the same classes, trip legs and
//! rates as `solver`, but N_T whole robots that draw their decisions, trips,
//! avoidances and threshold noise at random, tick by tick.
//!
//! The deterministic equations describe an infinitely large swarm, all of
//! whose robots respond to one F. A swarm of 15 does not: its F moves by
//! whole items, its robots leave one by one, and runs drift out of phase
//! with each other, so the ensemble mean of a finite swarm is not the
//! solution of the mean equations when those are nonlinear and delayed.
//! Sampling the same rates for 15 robots separates that finite-size effect
//! from the errors of the rates themselves (docs/model.md §13). Nothing
//! here is spatial: trips are drawn from the laws of `geometry` and
//! `trip`, avoidances from the encounter rates of `encounter`.

use crate::competition::Contest;
use crate::encounter::Encounters;
use crate::geometry::{TickPmf, TravelLaws};
use crate::harvest::Outcome;
use crate::solver::Feedback;
use crate::threading::ReturnLag;
use crate::trip::{Start, TripLegs};
use kernel::allocation::{
    artm_activity, artm_step, p_sigmoid, p_threshold, rtsm_theta_real, stimulus,
};
use kernel::world::State;
use kernel::{Config, PolicyKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Poisson, StandardNormal};

/// The random streams of one finite run, one per purpose.
struct Streams {
    exponents: ChaCha8Rng,
    decisions: ChaCha8Rng,
    trips: ChaCha8Rng,
    avoidances: ChaCha8Rng,
    thresholds: ChaCha8Rng,
    traps: ChaCha8Rng,
    /// Whether an item is in view as a trip starts, and which.
    in_view: ChaCha8Rng,
    /// Whether a sighting is on the outward leg (home by the gap left
    /// through).
    on_leg: ChaCha8Rng,
    /// Whether a capture loses its item, and the search after a loss.
    contests: ChaCha8Rng,
}

impl Streams {
    fn new(seed: u64) -> Self {
        let stream = |purpose: u64| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(purpose);
            r
        };
        Self {
            exponents: stream(1),
            decisions: stream(2),
            trips: stream(3),
            avoidances: stream(4),
            thresholds: stream(5),
            traps: stream(6),
            in_view: stream(7),
            on_leg: stream(8),
            contests: stream(9),
        }
    }
}

/// Draws from a tick law by its cumulative sums.
struct Draw {
    cdf: Vec<f64>,
}

impl Draw {
    fn new(pmf: &TickPmf) -> Self {
        let mut acc = 0.0;
        Self {
            cdf: pmf
                .p
                .iter()
                .map(|p| {
                    acc += p;
                    acc
                })
                .collect(),
        }
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> usize {
        let u = rng.random::<f64>() * self.cdf.last().copied().unwrap_or(1.0);
        self.cdf
            .partition_point(|c| *c <= u)
            .min(self.cdf.len() - 1)
    }
}

/// A scheduled step of a robot's trip.
#[derive(Clone, Copy, Debug)]
enum Step {
    /// Starts a leg in this state.
    To(State),
    /// Reaches the rim, where the crowd may trap it.
    AtRim,
    /// Reaches the rim by the gap it left through: the contact robot's
    /// crowd never traps it there, the foot-bot's seldom.
    AtOwnGap,
    /// Enters the nest from inside it (T2 ended there).
    Arrive,
    /// Enters the nest from the rim, freed from a trap.
    Freed,
}

/// An arrival trapped at the rim between two standing robots, until one
/// of them leaves.
struct Trapped {
    robot: usize,
    beside: [usize; 2],
}

/// One robot of a finite run.
struct Robot {
    n: u32,
    theta: f64,
    state: State,
    /// First tick at which a waiting robot may draw.
    eligible: usize,
    first_trip: bool,
    /// The run's count of arrivals that got in at the rim (other than
    /// own-gap returns; the freed included) when this robot last left
    /// (`ReturnLag`).
    left_at: usize,
}

/// One finite run's curves, every `stride` ticks.
pub struct FiniteRun {
    pub occupancy: [Vec<f64>; 6],
    pub food: Vec<f64>,
    pub m_v: Vec<f64>,
    pub v_f: f64,
    pub e_e: f64,
    pub m_v_final: f64,
}

/// The laws a finite run draws from, built once per (config, rates).
pub struct Setup {
    enc: Encounters,
    legs: TripLegs,
    exit_rim: Draw,
    /// With `Options::crowd_exit`, the foot-bot's exit from the rim by the
    /// crowd left standing when it goes (`Encounters::crowd_exit` at 0, 1,
    /// ... robots); otherwise empty, and every exit is `exit_rim`'s, at the
    /// mean crowd.
    exit_by_crowd: Vec<Draw>,
    exit_start: Draw,
    delivery: Draw,
    homing: Draw,
    /// P(no sighting in the first tau ticks out), up to T2.
    unseen: Vec<f64>,
    /// The running sums of the in-view outcomes' chances.
    in_view_cdf: Vec<f64>,
    /// Whether the crowd on the rim traps arrivals (`Options::congestion`).
    congestion: bool,
    /// Whether departures with an item in view race the earlier ones for
    /// it one by one (`Options::chases`, [`Chases`]) instead of by the
    /// same-tick race and the Poisson stream of takers.
    chases: bool,
    /// The control period (s).
    dt: f64,
}

impl Setup {
    /// The legs of `cfg` with the rates `fb` and the rim's encounters `enc`
    /// (the deterministic solution's, so both versions share them and the
    /// threading scenes run once), the rim trapping arrivals if `congestion`.
    pub fn new(cfg: &Config, fb: Feedback, enc: Encounters, congestion: bool) -> Self {
        let laws = TravelLaws::new(cfg);
        let legs = TripLegs::new(cfg, &laws, &enc, fb);
        let exit_by_crowd = (0..cfg.n_robots)
            .map_while(|n| enc.crowd_exit(n as f64))
            .map(|exit| {
                let times = exit.quantiles_s.into_iter();
                Draw::new(&TickPmf::from_durations(times, cfg.control_period))
            })
            .collect();
        Self {
            enc,
            exit_rim: Draw::new(&legs.exit_rim),
            exit_by_crowd,
            exit_start: Draw::new(&legs.exit_start),
            delivery: Draw::new(&legs.delivery),
            homing: Draw::new(&legs.homing),
            unseen: legs.search.survival(legs.timeout),
            in_view_cdf: legs
                .in_view
                .outcomes
                .iter()
                .scan(0.0, |acc, o| {
                    *acc += o.p;
                    Some(*acc)
                })
                .collect(),
            legs,
            congestion,
            chases: false,
            dt: cfg.control_period,
        }
    }

    /// The same with the departures' chases for the items in view
    /// (`Options::chases`) on or off.
    pub fn with_chases(mut self, chases: bool) -> Self {
        self.chases = chases;
        self
    }
}

/// Where robot `i`, entering the nest at tick `k`, goes: with an item to
/// Deposit (and to Wait `deposit` ticks later, scheduled here),
/// empty-handed to Wait.
fn arrival(
    i: usize,
    robot: &Robot,
    deposit: usize,
    k: usize,
    calendar: &mut [Vec<(usize, Step)>],
) -> State {
    if robot.state == State::Return {
        return State::Wait;
    }
    let at = (k + deposit.max(1)).min(calendar.len() - 1);
    calendar[at].push((i, Step::To(State::Wait)));
    State::Deposit
}

impl Setup {
    /// One look from where a robot stands on the rim: an item in view with
    /// the in-view chance, and which (by cumulative probability), from the
    /// `in_view` stream; no draw where nothing can be in view.
    fn look(&self, in_view: &mut ChaCha8Rng) -> Option<Outcome> {
        let outcomes = &self.legs.in_view.outcomes;
        if self.legs.in_view.chance() <= 0.0 {
            return None;
        }
        let w: f64 = in_view.random();
        let k = self.in_view_cdf.partition_point(|c| *c <= w);
        (k < outcomes.len()).then(|| outcomes[k])
    }

    /// Which item is in view, given that one is (by cumulative
    /// probability, from the `in_view` stream).
    fn look_given_one(&self, in_view: &mut ChaCha8Rng) -> Option<Outcome> {
        let outcomes = &self.legs.in_view.outcomes;
        let total = *self.in_view_cdf.last()?;
        let w = in_view.random::<f64>() * total;
        let k = self.in_view_cdf.partition_point(|c| *c <= w);
        Some(outcomes[k.min(outcomes.len() - 1)])
    }
}

/// The draws a trip's plan takes: its legs' durations (`trips`), and the
/// races for its items and the searches after a lost one (`contests`).
struct PlanDraws<'a> {
    trips: &'a mut ChaCha8Rng,
    contests: &'a mut ChaCha8Rng,
}

/// The plan of a search that begins at age `start` (the exit's end, or
/// where a lost in-view capture left the robot): a sighting at the first
/// tick whose survival falls below `u`; its capture loses the item with
/// the race's chance (`TripLegs::contest_at`), and the robot searches on
/// from there with a fresh draw, its clock since the start running; a
/// grabbed item is delivered (home by the gap it left through if `w` falls
/// below the chance that the sighting was on the outward leg). At T2 home
/// empty-handed, a capture still going then given up (`controller`,
/// `capture_gives_up`).
fn search_plan(
    legs: &TripLegs,
    start: usize,
    unseen: &[f64],
    (u, w): (f64, f64),
    (delivery, homing): (&Draw, &Draw),
    rng: PlanDraws,
) -> Vec<(usize, Step)> {
    let mut plan = Vec::with_capacity(3);
    let mut level = u;
    let home_from = legs.timeout.max(start);
    loop {
        let out = unseen.partition_point(|s| *s >= level);
        let sighting = start + out;
        if sighting > legs.timeout {
            break;
        }
        let (contest, after) = legs.contest_at(out);
        if contest.lost > 0.0 && rng.contests.random::<f64>() < contest.lost {
            plan.push((sighting, Step::To(State::Capture)));
            let back = sighting + after;
            if back > legs.timeout {
                break;
            }
            plan.push((back, Step::To(State::Search)));
            let resumed = (out + after).min(unseen.len() - 1);
            level = rng.contests.random::<f64>() * unseen[resumed];
            continue;
        }
        let at_rim = if w < legs.own_gap_at(out) {
            Step::AtOwnGap
        } else {
            Step::AtRim
        };
        let delivered = sighting + legs.capture;
        if legs.capture > 0 {
            plan.push((sighting, Step::To(State::Capture)));
        }
        if delivered > legs.timeout {
            break;
        }
        let home = delivered + delivery.sample(rng.trips);
        plan.push((delivered, Step::To(State::Delivery)));
        plan.push((home, at_rim));
        return plan;
    }
    // T2 ends inside the nest (still on the way out, or roaming there):
    // in at once.
    let inside = rng.trips.random::<f64>() < legs.homing_inside || start >= legs.timeout;
    let home = if inside {
        (home_from, Step::Arrive)
    } else {
        (home_from + homing.sample(rng.trips), Step::AtRim)
    };
    plan.push((home_from, Step::To(State::Return)));
    plan.push(home);
    plan
}

/// The plan of one trip that starts from `start` and is out of the nest
/// `exit` ticks later: its steps by age. Whether an item is in view at
/// once (trips from the rim only) comes from its own stream, so that the
/// searches' draws are those they would be without it.
fn trip_plan(
    setup: &Setup,
    start: Start,
    exit: usize,
    race: Race,
    rng: &mut Streams,
) -> Vec<(usize, Step)> {
    let legs = &setup.legs;
    let u: f64 = rng.trips.random();
    // The first look races the robots that left the rim in its tick, or,
    // with the chases, the earlier departures making for its item.
    let (seen, first) = match (start, race) {
        (Start::Lattice, _) => (None, First::SameTick(0)),
        (Start::Rim, Race::SameTick(rivals)) => {
            (setup.look(&mut rng.in_view), First::SameTick(rivals))
        }
        (Start::Rim, Race::Chase { book, robot, tick }) => {
            match book.look(setup, robot, tick, rng) {
                Some((o, lost_at)) => (Some(o), First::Decided(lost_at)),
                None => (None, First::SameTick(0)),
            }
        }
    };
    let Some(o) = seen else {
        let w: f64 = rng.on_leg.random();
        let draws = PlanDraws {
            trips: &mut rng.trips,
            contests: &mut rng.contests,
        };
        let laws = (&setup.delivery, &setup.homing);
        return search_plan(legs, exit, &setup.unseen, (u, w), laws, draws);
    };
    in_view_plan(setup, o, 0, first, rng)
}

/// How the first look of a trip from the rim ends: by the same-tick race
/// with `rivals` and the Poisson stream of takers, or as the chase
/// decided (`Chases::look`): the item grabbed, or lost at this age.
enum First {
    SameTick(usize),
    Decided(Option<usize>),
}

/// Whom a trip's first look races: the robots that left the rim in its
/// tick, or (`Options::chases`) the book of chases at tick `tick`.
enum Race<'a> {
    SameTick(usize),
    Chase {
        book: &'a mut Chases,
        robot: usize,
        tick: usize,
    },
}

/// The plan from age `at` of a robot with item `o` in view: it captures
/// the item and delivers it, or loses it to another robot, and then
/// another item may be in view at once from where it stood
/// (`TripKernels::new`; [`after_loss`]).
fn in_view_plan(
    setup: &Setup,
    o: Outcome,
    at: usize,
    first: First,
    rng: &mut Streams,
) -> Vec<(usize, Step)> {
    let legs = &setup.legs;
    let mut plan = Vec::with_capacity(3);
    let home = if rng.on_leg.random::<f64>() < legs.in_view_own_gap {
        Step::AtOwnGap
    } else {
        Step::AtRim
    };
    plan.push((at, Step::To(State::Capture)));
    let lost_at = match first {
        First::Decided(lost_at) => lost_at,
        First::SameTick(rivals) => {
            let win = legs.same_tick_win(rivals);
            let beaten = win < 1.0 && rng.contests.random::<f64>() >= win;
            let lost =
                beaten || o.contest.lost > 0.0 && rng.contests.random::<f64>() < o.contest.lost;
            lost.then(|| {
                at + if beaten {
                    legs.same_tick_loss_after(o.capture)
                } else {
                    o.lost_after
                }
            })
        }
    };
    match lost_at {
        None => {
            plan.push((at + o.capture, Step::To(State::Delivery)));
            plan.push((at + o.capture + o.delivery, home));
        }
        Some(at) => plan.extend(after_loss(setup, at, rng)),
    }
    plan
}

/// The plan of a robot that lost its item to another robot at age `at`:
/// back to Search; another item may be in view at once from where it
/// stood (its race the Poisson stream's), else it searches from there,
/// its clock since the start running.
fn after_loss(setup: &Setup, at: usize, rng: &mut Streams) -> Vec<(usize, Step)> {
    let legs = &setup.legs;
    let mut plan = vec![(at, Step::To(State::Search))];
    if at <= legs.timeout {
        if let Some(next) = setup.look(&mut rng.in_view) {
            plan.extend(in_view_plan(setup, next, at, First::SameTick(0), rng));
            return plan;
        }
    }
    let (u, w) = (rng.contests.random(), rng.on_leg.random());
    let draws = PlanDraws {
        trips: &mut rng.trips,
        contests: &mut rng.contests,
    };
    let laws = (&setup.delivery, &setup.homing);
    plan.extend(search_plan(legs, at, &setup.unseen, (u, w), laws, draws));
    plan
}

/// The chases of the finite version (`Options::chases`, docs/model.md
/// 13.2 "Chases"): every robot that left the rim with an item in view and
/// is making for it, the first to touch it of those that left for it.
/// Departures come in bursts (a rise of F, a T3 window), so a robot that
/// leaves with an item in view often finds others already on their way to
/// it; the Poisson stream of takers, independent of the capturer, misses
/// that. Here a departure makes for the item of an open chase with the
/// chance that a robot beside one making for an item has the same one
/// nearest (`Chases::look`); it then races the chase's leader by their
/// touching ticks (a tie by a fair coin), and the loser goes back to
/// Search at the winner's touch. The searchers' share of the takers stays
/// a Poisson stream (`Layout::searchers_take_rate`), drawn first: a
/// capture lost to a searcher opens no chase.
#[derive(Default)]
struct Chases {
    /// The leader of every chase still open (its touch to come).
    leaders: Vec<Chaser>,
    /// The leaders beaten by the last `look`: their plans are revised.
    beaten: Vec<(Chaser, usize)>,
    /// Departures from the rim so far, and of them those that left while
    /// a chase was open.
    departures: usize,
    beside_open: usize,
    /// Of those, the ones that made for an open chase's item.
    joined: usize,
}

/// The tick of a plan's step `age` ticks into a trip that left at tick
/// `left`: zero-length legs collapse onto the next tick.
fn tick_at(left: usize, age: usize) -> usize {
    left + age.max(1)
}

/// A robot making for an item in view: when it left, and the ticks of its
/// plan's delivery and homing steps (its touch and its arrival).
#[derive(Clone, Copy, Debug)]
struct Chaser {
    robot: usize,
    left: usize,
    touch: usize,
    home: usize,
}

impl Chases {
    /// What robot `robot`, leaving the rim at tick `tick`, has in view, and
    /// how its race for it ends: the age at which it loses the item, or
    /// `None` if it is the first to touch it (for now: a later departure
    /// may yet beat it, `beaten`). `None` overall: nothing in view.
    ///
    /// With chases open it makes for each one's item with the chance
    /// `s1` that a robot beside one making for an item has the same one
    /// (`TripLegs::beside_a_target`), in the order they opened; failing
    /// those, for another item with the chance `s2 / (1 - s1)` that it has
    /// another one in view then. With none open, an item is in view with
    /// the chance that keeps the departures' share with an item in view
    /// the layout's p (`InView::chance`): with the share f of this run's
    /// departures so far that left beside an open chase, `(p - f (s1 +
    /// s2)) / (1 - f)`. (The chased items are part of the layout's field:
    /// a departure beside one sees more than p, so the others see less.)
    /// Its capture is drawn from the in-view law.
    fn look(
        &mut self,
        setup: &Setup,
        robot: usize,
        tick: usize,
        rng: &mut Streams,
    ) -> Option<(Outcome, Option<usize>)> {
        self.leaders.retain(|c| c.touch > tick);
        let p = setup.legs.in_view.chance();
        if p <= 0.0 {
            return None;
        }
        let (s1, s2) = setup.legs.beside_a_target();
        let f = self.beside_open as f64 / self.departures.max(1) as f64;
        self.departures += 1;
        let joined = if self.leaders.is_empty() {
            let alone = ((p - f * (s1 + s2)) / (1.0 - f).max(1e-12)).clamp(0.0, 1.0);
            if rng.in_view.random::<f64>() >= alone {
                return None;
            }
            None
        } else {
            self.beside_open += 1;
            let joined = (0..self.leaders.len()).find(|_| rng.in_view.random::<f64>() < s1);
            self.joined += usize::from(joined.is_some());
            let other = s2 / (1.0 - s1).max(1e-12);
            if joined.is_none() && rng.in_view.random::<f64>() >= other {
                return None;
            }
            joined
        };
        let o = setup.look_given_one(&mut rng.in_view)?;
        // The searchers' share of the takers first: a capture they beat
        // opens no chase.
        let dt = setup.dt;
        let by_searcher = Contest::new(o.searcher_rate, o.capture as f64 * dt);
        if by_searcher.lost > 0.0 && rng.contests.random::<f64>() < by_searcher.lost {
            return Some((o, Some(by_searcher.lost_after_ticks(dt))));
        }
        let me = Chaser {
            robot,
            left: tick,
            touch: tick_at(tick, o.capture),
            home: tick_at(tick, o.capture + o.delivery),
        };
        let Some(k) = joined else {
            self.leaders.push(me);
            return Some((o, None));
        };
        let leader = self.leaders[k];
        let wins = me.touch < leader.touch
            || me.touch == leader.touch && rng.contests.random::<f64>() < 0.5;
        if !wins {
            return Some((o, Some(leader.touch - tick)));
        }
        self.beaten.push((leader, me.touch));
        self.leaders[k] = me;
        Some((o, None))
    }
}

/// Runs the finite model once with `seed`.
pub fn run(cfg: &Config, policy: PolicyKind, setup: &Setup, stride: usize, seed: u64) -> FiniteRun {
    let Setup {
        enc,
        legs,
        exit_rim,
        exit_by_crowd,
        exit_start,
        congestion,
        ..
    } = setup;
    let mut rng = Streams::new(seed);

    let steps = cfg.mission_steps as usize;
    let stride = stride.max(1);
    let t1 = cfg.t1_steps as usize;
    let n_total = cfg.n_robots;
    let theta0 = match policy {
        PolicyKind::Artm => cfg.artm.theta0,
        PolicyKind::Frtm => cfg.frtm.theta,
        PolicyKind::Rtsm => f64::NAN,
    };
    let mut robots: Vec<Robot> = (0..n_total)
        .map(|_| Robot {
            n: rng.exponents.random_range(cfg.n_min..=cfg.n_max),
            theta: theta0,
            state: State::Wait,
            // Robots on the lattice have waited since t = 0: they draw
            // from the first tick after T1.
            eligible: t1 + 1,
            first_trip: true,
            left_at: 0,
        })
        .collect();
    // Scheduled state changes by tick: (robot, new state).
    let horizon =
        steps + legs.timeout + legs.delivery.p.len() + legs.homing.p.len() + legs.deposit + 2;
    let mut calendar: Vec<Vec<(usize, Step)>> = vec![Vec::new(); horizon + 1];
    let mut trapped: Vec<Trapped> = Vec::new();
    let mut counts = [0usize; 6];
    counts[State::Wait.index()] = n_total;
    // Searchers still crossing the nest, and the ticks their exits end.
    let mut exiting = 0usize;
    let mut exits_ending = vec![0usize; horizon + 1];

    let mut out = FiniteRun {
        occupancy: Default::default(),
        food: Vec::with_capacity(steps / stride),
        m_v: Vec::with_capacity(steps / stride),
        v_f: 0.0,
        e_e: 0.0,
        m_v_final: 0.0,
    };
    let mut food = cfg.initial_food;
    let (mut avoidances, mut unreported, mut m_window) = (0u64, 0.0f64, 0.0f64);
    let (mut credited, mut deviation) = (0u64, 0.0);
    let mut last_departures = (0usize, 0usize);
    let mut leaving: Vec<(usize, Start)> = Vec::new();
    // Arrivals that got in at the rim so far (other than own-gap returns,
    // which fill the gap they left; the freed included: they change the
    // crowd as the threading chain's steps do), and this tick's own-gap
    // arrivals with the count since each left.
    let mut got_in = 0usize;
    let mut own_gap_lags: Vec<(f64, ReturnLag)> = Vec::new();
    let mut chases = Chases::default();

    for k in 1..=steps {
        exiting -= exits_ending[k];
        let mobile: usize = State::ALL
            .iter()
            .filter(|s| s.is_mobile())
            .map(|s| counts[s.index()])
            .sum();
        // The crowd on the rim: robots back from a trip, waiting or
        // depositing (those still on the start lattice stand inside).
        let on_rim =
            |r: &Robot| (r.state == State::Wait && !r.first_trip) || r.state == State::Deposit;
        let standing = robots.iter().filter(|r| on_rim(r)).count();
        let searching = counts[State::Search.index()];
        let trapped_now = trapped.len();

        // Scheduled steps during (t_{k-1}, t_k].
        let (mut contacts, mut arrivals) = (0usize, 0usize);
        own_gap_lags.clear();
        for (i, step) in std::mem::take(&mut calendar[k]) {
            let to = match step {
                Step::To(to) => to,
                Step::AtRim | Step::AtOwnGap => {
                    let own = matches!(step, Step::AtOwnGap);
                    let lag = ReturnLag::Counted(got_in - robots[i].left_at);
                    if own {
                        own_gap_lags.push((1.0, lag));
                    } else {
                        contacts += 1;
                    }
                    let p = match (*congestion, own) {
                        (false, _) => 0.0,
                        (true, false) => enc.trapped_share(standing as f64, trapped.len() as f64),
                        (true, true) => {
                            enc.own_gap_held_share(standing as f64, trapped.len() as f64, lag)
                        }
                    };
                    // (No draw where nothing can trap: the contact robot's
                    // own-gap arrivals keep the stream as it was.)
                    if (p > 0.0 || !own) && rng.traps.random::<f64>() < p {
                        // Beside two of the standing robots, at random.
                        let crowd: Vec<usize> =
                            (0..n_total).filter(|&j| on_rim(&robots[j])).collect();
                        if crowd.len() >= 2 {
                            let a = rng.traps.random_range(0..crowd.len());
                            let b = (a + rng.traps.random_range(1..crowd.len())) % crowd.len();
                            trapped.push(Trapped {
                                robot: i,
                                beside: [crowd[a], crowd[b]],
                            });
                            continue;
                        }
                    }
                    got_in += usize::from(!own);
                    arrival(i, &robots[i], legs.deposit, k, &mut calendar)
                }
                Step::Freed => {
                    got_in += 1;
                    arrival(i, &robots[i], legs.deposit, k, &mut calendar)
                }
                Step::Arrive => arrival(i, &robots[i], legs.deposit, k, &mut calendar),
            };
            let r = &mut robots[i];
            if to == State::Deposit || (to == State::Wait && r.state == State::Return) {
                arrivals += 1;
            }
            counts[r.state.index()] -= 1;
            counts[to.index()] += 1;
            if to == State::Wait {
                if r.state == State::Deposit {
                    food += 1.0;
                    credited += 1;
                }
                r.eligible = k + t1;
            }
            r.state = to;
        }

        // Costs and avoidances, with the rates of `encounter`.
        let en_route = mobile - trapped_now;
        let expected = cfg.control_period
            * (enc.rate(
                en_route as f64,
                searching as f64,
                exiting as f64,
                standing as f64,
            ) + enc.trapped_rate(standing as f64) * trapped_now as f64)
            + enc.at_nest(
                (last_departures.0 as f64, last_departures.1 as f64),
                (contacts as f64, &own_gap_lags),
                standing as f64,
                trapped_now as f64,
            );
        let avoid = if expected > 0.0 {
            Poisson::new(expected)
                .map(|p| p.sample(&mut rng.avoidances) as u64)
                .unwrap_or(0)
        } else {
            0
        };
        let active = (n_total - counts[State::Wait.index()]) as f64;
        food -= (cfg.robot_cost_per_step * active + cfg.swarm_cost_per_step) / cfg.food_energy;
        food -= avoid as f64 * cfg.avoidance_cost / cfg.food_energy;
        avoidances += avoid;
        unreported += avoid as f64;
        let out_there = mobile.max(arrivals);
        if out_there > 0 {
            let reported = unreported * arrivals as f64 / out_there as f64;
            m_window += reported;
            unreported -= reported;
        }

        // Decisions at t_k, robot by robot, as in the kernel.
        let s = stimulus(cfg.desired_food, food);
        let mut departures = (0usize, 0usize);
        leaving.clear();
        if s > 0.0 && food <= cfg.buffer_food {
            for (i, r) in robots.iter_mut().enumerate() {
                if r.state != State::Wait || k < r.eligible {
                    continue;
                }
                let n_wait = counts[State::Wait.index()];
                let p = match policy {
                    PolicyKind::Rtsm => p_sigmoid(
                        s,
                        rtsm_theta_real(n_total as f64, n_wait as f64, cfg.arena_side, m_window),
                        r.n,
                    ),
                    PolicyKind::Artm | PolicyKind::Frtm => p_threshold(s, r.theta, r.n),
                };
                if rng.decisions.random::<f64>() >= p {
                    continue;
                }
                let start = if r.first_trip {
                    departures.1 += 1;
                    Start::Lattice
                } else {
                    departures.0 += 1;
                    Start::Rim
                };
                counts[State::Wait.index()] -= 1;
                counts[State::Search.index()] += 1;
                r.state = State::Search;
                r.first_trip = false;
                r.left_at = got_in;
                leaving.push((i, start));
            }
            // The robots that left the rim in this tick race one another
            // for the items nearest in view of several (`competition`).
            let rivals = departures.0.saturating_sub(1);
            // Those that leave the rim go through the crowd that stays.
            let crowd = standing.saturating_sub(departures.0);
            for &(i, start) in &leaving {
                let exit = match start {
                    Start::Rim => match exit_by_crowd.get(crowd).or(exit_by_crowd.last()) {
                        Some(by_crowd) => by_crowd.sample(&mut rng.trips),
                        None => exit_rim.sample(&mut rng.trips),
                    },
                    Start::Lattice => exit_start.sample(&mut rng.trips),
                };
                if exit > 0 {
                    exiting += 1;
                    exits_ending[(k + exit + 1).min(horizon)] += 1;
                }
                let race = if setup.chases {
                    Race::Chase {
                        book: &mut chases,
                        robot: i,
                        tick: k,
                    }
                } else {
                    Race::SameTick(rivals)
                };
                let plan = trip_plan(setup, start, exit, race, &mut rng);
                // Leaders it beat lose at its touch (`Chases`).
                for (c, lost) in std::mem::take(&mut chases.beaten) {
                    for t in [c.touch, c.home] {
                        calendar[t.min(horizon)].retain(|(j, _)| *j != c.robot);
                    }
                    for (age, to) in after_loss(setup, lost - c.left, &mut rng) {
                        calendar[tick_at(c.left, age).min(horizon)].push((c.robot, to));
                    }
                }
                // The robots it held at the rim go in next tick.
                trapped.retain(|t| {
                    let held = t.beside.contains(&i);
                    if held {
                        calendar[(k + 1).min(horizon)].push((t.robot, Step::Freed));
                    }
                    !held
                });
                for (age, to) in plan {
                    calendar[tick_at(k, age).min(horizon)].push((i, to));
                }
            }
        }
        last_departures = departures;

        // The T3 window closes after the decisions of its instant.
        if cfg.t3_steps > 0 && (k as u64).is_multiple_of(cfg.t3_steps) {
            m_window = 0.0;
            if policy == PolicyKind::Artm {
                let a = artm_activity(cfg.desired_food, food);
                for r in &mut robots {
                    let xi: f64 = StandardNormal.sample(&mut rng.thresholds);
                    r.theta = artm_step(&cfg.artm, r.theta, a, xi);
                }
            }
        }

        deviation += (cfg.desired_food - food).abs();
        if k % stride == 0 {
            for s in State::ALL {
                out.occupancy[s.index()].push(counts[s.index()] as f64);
            }
            out.food.push(food);
            out.m_v.push(avoidances as f64 / n_total as f64);
        }
    }
    out.v_f = deviation / steps as f64;
    out.e_e = if credited > 0 {
        food / credited as f64
    } else {
        0.0
    };
    out.m_v_final = avoidances as f64 / n_total as f64;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::{solve, Options};

    #[test]
    fn sampled_trips_follow_the_trip_kernels() {
        // The finite version's trip plans and the equations' trip kernels
        // are two readings of one law: over 40,000 sampled trips from the
        // rim (a world dense enough that captures are lost), the share
        // delivered and the losses per trip (captures that go back to
        // Search; one given up at T2 is not a loss) agree with
        // `TripKernels` within four standard errors. With 6 robots leaving
        // in the same tick, the kernels are the equations' mixture: won
        // (`TripLegs::same_tick_win`) and lost at once
        // (`TripKernels::lost_in_same_tick`).
        let cfg = Config {
            n_robots: 25,
            arena_side: 3.0,
            ..Config::default()
        };
        let sol = solve(&cfg, PolicyKind::Rtsm, Options::default());
        let setup = Setup::new(&cfg, sol.feedback, sol.encounters.clone(), true);
        let kernels = crate::trip::TripKernels::new(&setup.legs, Start::Rim);
        let lost_at_once = crate::trip::TripKernels::lost_in_same_tick(&setup.legs);
        assert!(kernels.losses > 0.02, "{}", kernels.losses);
        for rivals in [0, 6] {
            let win = setup.legs.same_tick_win(rivals);
            if rivals > 0 {
                assert!(win < 0.95, "same-tick races must matter here: {win}");
            }
            let mix = |a: f64, b: f64| win * a + (1.0 - win) * b;
            let p = mix(kernels.success(), lost_at_once.success());
            let expected_losses = mix(kernels.losses, lost_at_once.losses);
            let mut rng = Streams::new(3);
            let n = 40_000;
            let (mut delivered, mut losses, mut sq) = (0usize, 0usize, 0.0);
            for _ in 0..n {
                let exit = setup.exit_rim.sample(&mut rng.trips);
                let plan = trip_plan(&setup, Start::Rim, exit, Race::SameTick(rivals), &mut rng);
                let lost = plan
                    .windows(2)
                    .filter(|w| {
                        matches!(w[0].1, Step::To(State::Capture))
                            && matches!(w[1].1, Step::To(State::Search))
                    })
                    .count();
                losses += lost;
                sq += (lost * lost) as f64;
                delivered += usize::from(
                    plan.iter()
                        .any(|s| matches!(s.1, Step::To(State::Delivery))),
                );
            }
            let share = delivered as f64 / n as f64;
            let se = (p * (1.0 - p) / n as f64).sqrt();
            assert!(
                (share - p).abs() < 4.0 * se,
                "{rivals} rivals: delivered {share} against {p} (se {se})"
            );
            let mean = losses as f64 / n as f64;
            let se = ((sq / n as f64 - mean * mean) / n as f64).sqrt();
            assert!(
                (mean - expected_losses).abs() < 4.0 * se,
                "{rivals} rivals: losses {mean} against {expected_losses} (se {se})"
            );
        }
    }

    #[test]
    fn robots_are_conserved_and_runs_are_reproducible() {
        let cfg = Config::default();
        for policy in PolicyKind::ALL {
            let sol = solve(&cfg, policy, Options::default());
            for chases in [false, true] {
                let setup = Setup::new(&cfg, sol.feedback, sol.encounters.clone(), true)
                    .with_chases(chases);
                let a = run(&cfg, policy, &setup, 10, 7);
                let b = run(&cfg, policy, &setup, 10, 7);
                assert_eq!(a.food, b.food);
                for j in 0..a.food.len() {
                    let total: f64 = a.occupancy.iter().map(|o| o[j]).sum();
                    assert_eq!(total, 15.0);
                }
            }
        }
    }

    #[test]
    fn chases_keep_the_in_view_share_and_race_by_touch() {
        // Departures in pairs, a tick apart, the pairs 2,000 ticks apart
        // (every chase closed): the second of a pair leaves beside at most
        // one open chase. Statistics over 100,000 pairs, each within four
        // standard errors: the share of departures with an item in view is
        // the layout's p (the first of a pair looks alone, with the chance
        // that makes up for the second's, `Chases::look`); a second beside
        // an open chase makes for its item with chance s1. Every race is
        // decided by the touching ticks: a loser loses at the winner's
        // touch, a beaten leader is handed over at the newcomer's.
        let cfg = Config {
            n_robots: 30,
            ..Config::default()
        };
        let sol = solve(&cfg, PolicyKind::Rtsm, Options::default());
        let setup = Setup::new(&cfg, sol.feedback, sol.encounters.clone(), true).with_chases(true);
        let p = setup.legs.in_view.chance();
        let (s1, s2) = setup.legs.beside_a_target();
        assert!(p > 0.05 && s1 > 0.05 && s2 > 0.05, "{p} {s1} {s2}");
        let mut book = Chases::default();
        let mut rng = Streams::new(3);
        let pairs = 100_000;
        let (mut seen, mut beside) = (0usize, 0usize);
        for n in 0..pairs {
            let tick = 2_000 * (n + 1);
            let first = book.look(&setup, 0, tick, &mut rng);
            seen += usize::from(first.is_some());
            let open = book.leaders.len();
            assert!(open <= 1);
            let second = book.look(&setup, 1, tick + 1, &mut rng);
            seen += usize::from(second.is_some());
            if open == 1 {
                beside += 1;
            }
            let Some((o, lost_at)) = second else {
                continue;
            };
            let beaten = std::mem::take(&mut book.beaten);
            let touch = tick_at(tick + 1, o.capture);
            match (lost_at, beaten.as_slice()) {
                // Lost, to a searcher or to the leader (at its touch, no
                // later than its own).
                (Some(age), []) => {
                    let leader = book.leaders.iter().find(|c| c.robot == 0);
                    if let Some(leader) = leader.filter(|c| c.touch == tick + 1 + age) {
                        assert!(leader.touch <= touch);
                    }
                }
                // It beat the leader: handed over at its touch.
                (None, [(leader, at)]) => {
                    assert_eq!(*at, touch);
                    assert!(touch <= leader.touch);
                    assert_eq!(book.leaders.len(), 1);
                    assert_eq!(book.leaders[0].robot, 1);
                }
                (None, []) => {}
                other => panic!("{other:?}"),
            }
        }
        let share = seen as f64 / (2 * pairs) as f64;
        let se = (p * (1.0 - p) / (2 * pairs) as f64).sqrt();
        assert!((share - p).abs() < 4.0 * se, "{share} vs {p}");
        assert_eq!(book.beside_open, beside);
        let rate = book.joined as f64 / beside as f64;
        let se = (s1 * (1.0 - s1) / beside as f64).sqrt();
        assert!((rate - s1).abs() < 4.0 * se, "{rate} vs {s1}");
    }
}
