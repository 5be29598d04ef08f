/* Core-to-core latency: one cache line bounced between a thread pinned to CPU 0 and one
 * pinned to CPU 1, 2 million round trips (docs/performance-log.md, "The two cores are 250 ns
 * apart"). On one chiplet of a modern x86 the one-way figure is 20–40 ns; across sockets or
 * chiplets 100–250 ns. A parallel pass pays it for every line one thread writes and the
 * other reads next.
 *
 *   gcc -O2 -pthread benchmarks/core_latency.c -o /tmp/core_latency && /tmp/core_latency
 *   (or: .venv/bin/python benchmarks/cores_check.py latency)
 */
#define _GNU_SOURCE
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <stdatomic.h>
#include <time.h>
static _Atomic long flag __attribute__((aligned(64)));
static int N = 2000000;
static void pin(int c){cpu_set_t s;CPU_ZERO(&s);CPU_SET(c,&s);pthread_setaffinity_np(pthread_self(),sizeof s,&s);}
static void* pong(void*a){pin(1);for(long i=0;i<N;i++){while(atomic_load_explicit(&flag,memory_order_acquire)!=2*i+1);atomic_store_explicit(&flag,2*i+2,memory_order_release);}return 0;}
int main(){pthread_t t;pin(0);pthread_create(&t,0,pong,0);struct timespec a,b;clock_gettime(CLOCK_MONOTONIC,&a);
for(long i=0;i<N;i++){atomic_store_explicit(&flag,2*i+1,memory_order_release);while(atomic_load_explicit(&flag,memory_order_acquire)!=2*i+2);}
clock_gettime(CLOCK_MONOTONIC,&b);pthread_join(t,0);double ns=((b.tv_sec-a.tv_sec)*1e9+(b.tv_nsec-a.tv_nsec))/N;printf("round trip %.1f ns (one-way %.1f ns)\n",ns,ns/2);}
