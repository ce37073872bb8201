//! brace's own primal-dual interior-point method (in the manner of Waechter & Biegler 2006).
