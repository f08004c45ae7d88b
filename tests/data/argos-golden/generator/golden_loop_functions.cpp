/*
 * Loop functions for the golden-reading generator. They are compiled against ARGoS by
 * generate.py (never by chainsim's build) and do two things, each only when asked:
 *
 *   <loop_functions library="..." label="golden_loop_functions"
 *                   floor="landmarks" poses="FILE" />
 *
 * floor="landmarks"  paints the study's landmarks floor, for the cases of proximity.json,
 *                    ground.json, rab.json and scanner.json: the nest x in [-2,2], y in [-5,-1]
 *                    (bounds included) is GRAY90, five discs of radius 0.3 (squared distance
 *                    strictly below 0.3*0.3) are BLACK, the rest WHITE.
 * poses="FILE"       writes, after Init (tick 0) and after every step, one JSON line per
 *                    foot-bot, box and cylinder: id, tick, position and orientation
 *                    quaternion (w,x,y,z), every number as %.17g. A step's line holds the
 *                    pose after that tick's physics, the pose that tick's sensors saw.
 */
#include <argos3/core/simulator/loop_functions.h>
#include <argos3/core/simulator/entity/embodied_entity.h>
#include <argos3/plugins/robots/foot-bot/simulator/footbot_entity.h>
#include <argos3/plugins/simulator/entities/box_entity.h>
#include <argos3/plugins/simulator/entities/cylinder_entity.h>
#include <argos3/core/utility/math/vector2.h>
#include <argos3/core/utility/datatypes/color.h>

#include <cstdio>
#include <string>
#include <vector>

using namespace argos;

class CGoldenLoopFunctions : public CLoopFunctions {

public:

   void Init(TConfigurationNode& t_tree) override {
      GetNodeAttributeOrDefault(t_tree, "floor", m_strFloor, m_strFloor);
      if(m_strFloor != "" && m_strFloor != "landmarks") {
         THROW_ARGOSEXCEPTION("golden_loop_functions: unknown floor \"" << m_strFloor << "\"");
      }
      m_vecTargets = {
         CVector2(-3.5, -4.5), CVector2(-3.5, 4.0), CVector2(1.0, 4.5),
         CVector2(3.5, 3.0), CVector2(3.0, -4.5)
      };
      std::string strPoses;
      GetNodeAttributeOrDefault(t_tree, "poses", strPoses, strPoses);
      if(strPoses != "") {
         m_pFile = std::fopen(strPoses.c_str(), "w");
         if(m_pFile == nullptr) {
            THROW_ARGOSEXCEPTION("golden_loop_functions: cannot write \"" << strPoses << "\"");
         }
         WritePoses();
      }
   }

   void PostStep() override {
      WritePoses();
   }

   void Destroy() override {
      if(m_pFile != nullptr) {
         std::fclose(m_pFile);
         m_pFile = nullptr;
      }
   }

   CColor GetFloorColor(const CVector2& c_pos) override {
      if(m_strFloor == "landmarks") {
         if(c_pos.GetX() >= -2.0 && c_pos.GetX() <= 2.0 &&
            c_pos.GetY() >= -5.0 && c_pos.GetY() <= -1.0) {
            return CColor::GRAY90;
         }
         const Real fRadius = 0.3;
         for(const CVector2& cTarget : m_vecTargets) {
            if(SquareDistance(c_pos, cTarget) < fRadius * fRadius) {
               return CColor::BLACK;
            }
         }
      }
      return CColor::WHITE;
   }

private:

   /* Every entity of one type, in id order (the order of ARGoS's map per type and id). */
   template<class ENTITY> void WritePosesOf(const char* pch_type, UInt32 un_tick) {
      auto itType = GetSpace().GetEntityMapPerTypePerId().find(pch_type);
      if(itType == GetSpace().GetEntityMapPerTypePerId().end()) return;
      for(auto& tEntry : itType->second) {
         ENTITY& cEntity = *any_cast<ENTITY*>(tEntry.second);
         const SAnchor& sAnchor = cEntity.GetEmbodiedEntity().GetOriginAnchor();
         std::fprintf(m_pFile,
                      "{\"tick\":%u,\"type\":\"%s\",\"id\":\"%s\","
                      "\"position\":[%.17g,%.17g,%.17g],\"orientation\":[%.17g,%.17g,%.17g,%.17g]}\n",
                      un_tick, pch_type, cEntity.GetId().c_str(),
                      sAnchor.Position.GetX(), sAnchor.Position.GetY(), sAnchor.Position.GetZ(),
                      sAnchor.Orientation.GetW(), sAnchor.Orientation.GetX(),
                      sAnchor.Orientation.GetY(), sAnchor.Orientation.GetZ());
      }
   }

   void WritePoses() {
      if(m_pFile == nullptr) return;
      const UInt32 unTick = GetSpace().GetSimulationClock();
      WritePosesOf<CFootBotEntity>("foot-bot", unTick);
      WritePosesOf<CBoxEntity>("box", unTick);
      WritePosesOf<CCylinderEntity>("cylinder", unTick);
      std::fflush(m_pFile);
   }

   std::string m_strFloor;
   std::vector<CVector2> m_vecTargets;
   std::FILE* m_pFile = nullptr;
};

REGISTER_LOOP_FUNCTIONS(CGoldenLoopFunctions, "golden_loop_functions")
