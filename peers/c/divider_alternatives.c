/* A standalone experiment (own code): does the `divide` kernel's step get faster with
 * fewer divider operations per cell? Its two passes over one band of 100 x 200 cells,
 * f64, AVX-512, in the shape of the crate's kernel (pass 1: v' = N / Q; pass 2: the
 * recovery multiplied through by mu2 + v', a root and a divide), with the root, the
 * divide or both replaced by the AVX-512 estimate (`vrsqrt14pd`, `vrcp14pd`, 14 bits)
 * refined by two Newton steps, accuracy aside. Prints the fastest of 30 rounds of 200
 * steps of each form. AMD EPYC Zen 5 (family 26 model 2), 2026-12-25, ten runs in a row,
 * time over the root + divide form's (0.71-0.83 ns per cell), median (range): rsqrt14 +
 * 2 Newton 1.15 (0.98-1.20), rcp14 + 2 Newton 1.12 (1.08-1.18), both 1.43 (1.23-1.48).
 * The multiply-adds that replace a divider operation cost more than it: the kernel is
 * bound by its divider and its multiply-add ports together.
 * Build: gcc -O3 -march=native divider_alternatives.c -o divider_alternatives */
#include <immintrin.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#define N (100*200)
static double *V,*VN,*W,*S;
static const double dt=0.02,k=8,a=0.15,eps=0.002,mu1=0.2,mu2=0.3;
static inline __m512d rsq(__m512d x){ // 1/sqrt(x): 14 bits, then two Newton steps
  __m512d y=_mm512_rsqrt14_pd(x), h=_mm512_mul_pd(_mm512_set1_pd(0.5),x), t=_mm512_set1_pd(1.5);
  y=_mm512_mul_pd(y,_mm512_fnmadd_pd(h,_mm512_mul_pd(y,y),t));
  y=_mm512_mul_pd(y,_mm512_fnmadd_pd(h,_mm512_mul_pd(y,y),t));
  return y;}
static inline __m512d rcp(__m512d x){ // 1/x: 14 bits, then two Newton steps
  __m512d y=_mm512_rcp14_pd(x), two=_mm512_set1_pd(2);
  y=_mm512_mul_pd(y,_mm512_fnmadd_pd(x,y,two));
  y=_mm512_mul_pd(y,_mm512_fnmadd_pd(x,y,two));
  return y;}
static void pass1(void){
  __m512d DT=_mm512_set1_pd(dt),K=_mm512_set1_pd(dt*k),A=_mm512_set1_pd(a),ONE=_mm512_set1_pd(1);
  for(int i=0;i<N;i+=8){__m512d v=_mm512_loadu_pd(V+i),w=_mm512_loadu_pd(W+i),s=_mm512_loadu_pd(S+i);
    __m512d n=_mm512_fmadd_pd(DT,_mm512_fnmadd_pd(v,w,s),v);
    __m512d q=_mm512_fmadd_pd(_mm512_mul_pd(K,_mm512_sub_pd(v,A)),_mm512_sub_pd(v,ONE),ONE);
    _mm512_storeu_pd(VN+i,_mm512_div_pd(n,q));}}
static void pass2(int mode){
  for(int i=0;i<N;i+=8){__m512d vn=_mm512_loadu_pd(VN+i),w=_mm512_loadu_pd(W+i);
    __m512d c=_mm512_mul_pd(_mm512_set1_pd(k),_mm512_mul_pd(vn,_mm512_sub_pd(vn,_mm512_set1_pd(a+1))));
    __m512d p=_mm512_add_pd(_mm512_set1_pd(mu2),vn), Aq=_mm512_set1_pd(dt*mu1);
    __m512d B=_mm512_fmadd_pd(p,_mm512_set1_pd(1+dt*eps),_mm512_mul_pd(Aq,c));
    __m512d C=_mm512_mul_pd(p,_mm512_fmsub_pd(_mm512_set1_pd(dt*eps),c,w));
    __m512d D=_mm512_max_pd(_mm512_fnmadd_pd(_mm512_mul_pd(_mm512_set1_pd(4),Aq),C,_mm512_mul_pd(B,B)),_mm512_setzero_pd());
    __m512d r= (mode&1)? _mm512_mul_pd(D,rsq(D)) : _mm512_sqrt_pd(D);
    __m512d x=_mm512_add_pd(B,r), m2c=_mm512_mul_pd(_mm512_set1_pd(-2),C);
    __m512d wn= (mode&2)? _mm512_mul_pd(m2c,rcp(x)) : _mm512_div_pd(m2c,x);
    _mm512_storeu_pd(W+i,wn); _mm512_storeu_pd(VN+i,vn);}}
static double now(){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec+t.tv_nsec*1e-9;}
int main(void){_mm_setcsr(_mm_getcsr()|0x8040);
  V=aligned_alloc(64,N*8);VN=aligned_alloc(64,N*8);W=aligned_alloc(64,N*8);S=aligned_alloc(64,N*8);
  double best[4]={1e9,1e9,1e9,1e9};
  for(int r=0;r<30;r++)for(int m=0;m<4;m++){
    srand(1);for(int i=0;i<N;i++){V[i]=1.1*rand()/RAND_MAX;W[i]=2.0*rand()/RAND_MAX;S[i]=0.01;}
    double t=now(); for(int s=0;s<200;s++){pass1(); pass2(m);} double e=(now()-t)/200/N*1e9; if(e<best[m])best[m]=e;}
  printf("ns/cell: root+divide %.3f, rsqrt14+2NR %.3f, rcp14+2NR %.3f, both %.3f\n",best[0],best[1],best[2],best[3]);}
