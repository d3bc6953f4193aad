#include "tribo_charge_totals.h"

namespace TriboDEM {

void ChargeTotals::reduce(MPI_Comm world, double scale, const TransferCounts &transfers, bool in_run, long long &ncontact_last)
{
  std::vector<double> global(local.size());
  MPI_Allreduce(local.data(), global.data(), (int) local.size(), MPI_DOUBLE, MPI_SUM, world);
  vec.assign(size(ntypes), 0.0);
  vec[0] = global[0] * scale;
  vec[1] = global[1] * scale;
  vec[2] = static_cast<double>(transfers.grain_grain + transfers.grain_wall);
  if (in_run) ncontact_last = static_cast<long long>(global[2 + 2 * ntypes]);
  vec[3] = static_cast<double>(ncontact_last);
  for (int t = 0; t < 2 * ntypes; t++) vec[4 + t] = global[2 + t] * scale;
  vec[4 + 2 * ntypes] = static_cast<double>(transfers.grain_grain);
  vec[5 + 2 * ntypes] = static_cast<double>(transfers.grain_wall);
  vec[6 + 2 * ntypes] = transfers.wall_charge * scale;
}

}    // namespace TriboDEM
