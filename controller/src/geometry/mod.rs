//! Computational geometry of obstacle clusters, paper §3.2: Graham-scan convex hull (Table 1),
//! rotating-calipers diameter (Table 2), and the danger circle built from them.
