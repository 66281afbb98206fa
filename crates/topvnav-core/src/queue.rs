//! A monotone priority queue for shortest-path searches with non-negative steps: a ring of
//! first-in first-out buckets of equal width (Dial's algorithm, CACM 1969). Every push and
//! pop is O(1). With the width at most the smallest step, a search that takes its buckets in
//! order settles each node at its exact cost (the planner's fast march uses a quarter-cell
//! width; the simulator's grid Dijkstra half a cell).

/// A monotone queue of items by cost: a ring of first-in first-out buckets `width` wide,
/// enough of them to hold every cost within `max_step` of the smallest (no update raises a
/// cost by more than one cell's step).
pub struct BucketQueue {
    /// Buckets per unit of cost (one over the width): a product where a quotient would be
    /// on every push's critical path.
    per_unit: f32,
    buckets: Vec<Bucket>,
    /// The bucket being emptied, counted from zero.
    at: usize,
    len: usize,
}

/// One bucket: its items in the order pushed and how many have been popped. A bucket is
/// emptied before the next is taken (pushes may still join it meanwhile), so a plain vector
/// with a read position serves as its first-in first-out queue, cleared once empty.
#[derive(Default)]
struct Bucket {
    items: Vec<u32>,
    taken: usize,
}

impl BucketQueue {
    /// An empty queue of buckets `width` wide, for searches whose steps never exceed
    /// `max_step`.
    pub fn new(width: f32, max_step: f32) -> Self {
        let n = ((max_step / width).ceil() as usize + 2).next_power_of_two();
        Self { per_unit: 1.0 / width, buckets: (0..n).map(|_| Bucket::default()).collect(), at: 0, len: 0 }
    }

    /// The bucket (counted from zero, not wrapped) an item pushed now at cost `key` would
    /// join. An item still queued whose cost is lowered needs no second entry when the old
    /// and the new cost give the same bucket: it leaves that bucket no later than a new entry
    /// would.
    #[inline]
    pub fn bucket_of(&self, key: f32) -> usize {
        ((key * self.per_unit) as usize).max(self.at)
    }

    /// Adds `item` at cost `key` (at least the cost last popped, less one bucket).
    pub fn push(&mut self, key: f32, item: u32) {
        let b = self.bucket_of(key);
        let n = self.buckets.len();
        self.buckets[b & (n - 1)].items.push(item);
        self.len += 1;
    }

    /// The first cell of the lowest non-empty bucket; stale entries (a cell queued again at
    /// a lower cost) are the caller's to skip.
    pub fn pop(&mut self) -> Option<u32> {
        if self.len == 0 {
            return None;
        }
        let n = self.buckets.len();
        loop {
            let bucket = &mut self.buckets[self.at & (n - 1)];
            if let Some(&item) = bucket.items.get(bucket.taken) {
                bucket.taken += 1;
                self.len -= 1;
                return Some(item);
            }
            bucket.items.clear();
            bucket.taken = 0;
            self.at += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bucket_queue_pops_bucket_by_bucket_first_in_first_out() {
        let mut q = BucketQueue::new(0.25, 1.0);
        for (k, item) in [(0.6f32, 0), (0.1, 1), (0.7, 2), (0.2, 3), (1.1, 4)] {
            q.push(k, item);
        }
        // Buckets [0, 0.25): 1, 3; [0.5, 0.75): 0, 2; [1.0, 1.25): 4.
        let mut got = vec![q.pop().unwrap(), q.pop().unwrap(), q.pop().unwrap()];
        q.push(0.9, 5); // a push between pops, above the bucket being emptied
        while let Some(i) = q.pop() {
            got.push(i);
        }
        assert_eq!(got, vec![1, 3, 0, 2, 5, 4]);
    }

    #[test]
    fn a_keys_bucket_is_in_order_and_at_most_one_off_the_exact_quotient() {
        // The planner's width (a quarter of a 5 cm cell) is no power of two: the product with
        // 1/width may land a key one bucket off key/width (computed exactly here) right at a
        // boundary, but never out of order.
        let width = 0.05f32 * 0.25;
        let q = BucketQueue::new(width, 1.0);
        let (mut last, mut off) = (0usize, 0usize);
        for k in 0..200_000u32 {
            let key = k as f32 * 0.000137;
            let b = q.bucket_of(key);
            assert!(b >= last, "key {key}: bucket {b} below the previous key's {last}");
            last = b;
            let exact = (f64::from(key) / f64::from(width)).floor() as usize;
            assert!(b.abs_diff(exact) <= 1, "key {key}: bucket {b}, exactly {exact}");
            off += usize::from(b != exact);
        }
        // The last key, 199,999 × 0.000137 = 27.3999 m, is 2191.99 widths.
        assert_eq!(last, 2191);
        assert!(off < 100, "{off} of 200,000 keys off their exact bucket");
    }

    #[test]
    fn the_bucket_queue_pops_by_bucket_then_push_order_over_many_turns_of_its_ring() {
        // A search's use: after each pop, pushes at most `max_step` above the cost popped
        // (into the bucket being emptied, too). The order must be by bucket (never below the
        // one being emptied), then by push, as a sorted list of (bucket, push number) gives.
        let (width, max_step) = (0.25f32, 1.0f32);
        let mut q = BucketQueue::new(width, max_step);
        let mut model: Vec<(usize, usize, u32)> = Vec::new();
        let (mut at, mut pushed, mut state) = (0usize, 0usize, 7u64);
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 33) as u32
        };
        let mut keys = vec![0.0f32];
        q.push(0.0, 0);
        model.push((0, 0, 0));
        while let Some(item) = q.pop() {
            let k = model.iter().enumerate().min_by_key(|(_, &(b, n, _))| (b, n)).map(|(k, _)| k);
            let (b, _, want) = model.swap_remove(k.expect("the model holds what the queue holds"));
            assert_eq!(item, want);
            at = at.max(b);
            let base = keys[item as usize];
            let children = if pushed < 3000 { 1 + next() % 2 } else { 0 };
            for _ in 0..children {
                let key = base + (next() % 1000) as f32 / 1000.0 * max_step;
                let id = keys.len() as u32;
                keys.push(key);
                q.push(key, id);
                pushed += 1;
                model.push((((key * (1.0 / width)) as usize).max(at), pushed, id));
            }
        }
        assert!(model.is_empty() && q.pop().is_none(), "{} left in the model", model.len());
        assert!(at > 24, "the ring of {} buckets turned only to bucket {at}", q.buckets.len());
    }
}
